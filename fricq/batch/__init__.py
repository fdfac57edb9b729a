"""Many logs at once: parallel identify with a content-hash cache, gates, trends, and the
output folder (:mod:`fricq.batch.output`)."""

from fricq.batch.gates import Gate, GateError, parse_gate
from fricq.batch.output import (
    SUMMARY_FIELDS,
    BatchOutputs,
    figures_dir,
    read_results,
    write_outputs,
)
from fricq.batch.runner import (
    BatchReport,
    Job,
    flatten,
    flatten_units,
    job_key,
    process,
    run_batch,
)
from fricq.batch.trend import Trend, drift_test, trends

__all__ = [
    "SUMMARY_FIELDS",
    "BatchOutputs",
    "BatchReport",
    "Gate",
    "GateError",
    "Job",
    "Trend",
    "drift_test",
    "figures_dir",
    "flatten",
    "flatten_units",
    "job_key",
    "parse_gate",
    "process",
    "read_results",
    "run_batch",
    "trends",
    "write_outputs",
]
