"""Fast subset of the concealed-effect benchmark (benchmarks/diagnose) and the contracts."""

import json

import numpy as np
import pytest

from fricq.cli import main
from fricq.diagnose import EFFECTS, diagnose
from fricq.diagnose.generator import CASES, benchmark_rig, generate
from fricq.errors import InputError
from fricq.io.recording import Recording
from fricq.rig import dump_rig

RIG = benchmark_rig()
# few replicates keep CI fast; the benchmark uses 19 (family-wise level 5 %)
N_BOOT = 4
_CACHE: dict = {}


def _diagnosis(case, seed=3):
    if (case, seed) not in _CACHE:
        rec, truth = generate(case, seed=seed, duration=45.0)
        _CACHE[case, seed] = (diagnose(rec, RIG, n_boot=N_BOOT), truth)
    return _CACHE[case, seed]


def _named(result, effect):
    for f in result.findings:
        if f.effect == effect or effect in f.alternatives:
            return f
    return None


def test_catalogue_holds_the_public_names_and_parameters():
    expected = {"stribeck": ("vs", "delta_F"), "presliding": ("sigma0",),
                "position_dependent_friction": ("x_lo", "x_hi", "gain"),
                "cable_spring": ("k", "x0"), "rail_tilt": ("force",),
                "pivot_friction": ("b", "c"), "actuator_delay": ("delay",),
                "actuator_lag": ("tau",), "current_saturation": ("i_max",),
                "payload_mass": ("delta_M",), "force_constant_error": ("scale",),
                "cogging": ("amplitude", "pitch"), "backlash": ("width", "motor_mass")}
    for name, params in expected.items():
        assert EFFECTS[name].parameters == params


def test_gap_current_crosses_the_gap_in_the_time_of_a_constant_force():
    # analytic truth: a drive reversed to a constant -F flies the motor side (m_b) across
    # the gap w in t = sqrt(2 m_b w / F); the impact falls inside its sample, and the
    # momentum the cart receives over the crossing is the drive's impulse
    from fricq.diagnose.catalogue import _gap_current

    dt, beta, m_b, w, i0 = 1e-3, 2.0, 0.5, 4e-4, 3.0
    i = np.concatenate([np.full(100, i0), np.full(200, -i0)])
    zero_a = np.zeros_like(i)
    out = _gap_current(i, zero_a, zero_a, beta, w, m_b, dt)
    t_cross = np.sqrt(2.0 * m_b * w / (beta * i0))  # 8.2 samples
    zero = np.flatnonzero(out[100:] == 0.0)
    assert zero.size * dt <= t_cross < (zero.size + 1) * dt
    k = 100 + zero[-1] + 1
    assert np.sum(out[100:k + 1]) == pytest.approx(-i0 * (k - 99), rel=1e-9)
    assert np.all(out[:100] == i0) and np.all(out[k + 1:] == -i0)


def test_gap_stays_shut_while_a_decelerating_cart_carries_the_motor_side():
    # engaged, the motor side presses on the cart with beta i - m_b a: a cart decelerating
    # at 2 m/s^2 keeps a 0.5 kg motor side leaning on it while the drive is above -1 N
    from fricq.diagnose.catalogue import _gap_current

    beta, m_b, dt = 2.0, 0.5, 1e-3
    i = np.concatenate([np.full(50, 1.0), np.full(50, -0.4 / beta)])
    a = np.full(i.size, -2.0)
    out = _gap_current(i, a, a, beta, 2e-4, m_b, dt)
    assert np.array_equal(out, i)
    opened = _gap_current(i, np.zeros_like(i), np.zeros_like(i), beta, 2e-4, m_b, dt)
    assert np.any(opened[50:] != i[50:])


def test_an_identified_backlash_is_named_before_an_equal_mass_or_gain():
    # backlash holds payload_mass (width 0), the exact alternative of a force-constant
    # error: within the tie it is named first, and neither follows it as a finding;
    # outside the tie the better weak-form gain stays first unless the gap's k-step
    # prediction beats its model
    from fricq.diagnose.pipeline import Finding, _confounded, _prefer_nesting
    from fricq.diagnose.select import CandidateFit

    def fit(name, gain):
        return CandidateFit(effect=name, nl=None, params={}, coef=np.zeros(1), gain=gain,
                            folds_won=8, dbic=100.0, size=1.0, floor=0.1, unit="-")

    fce, mass, gap = (fit("force_constant_error", 0.987), fit("payload_mass", 0.984),
                      fit("backlash", 0.984))
    assert _prefer_nesting(fce, [fce, mass, gap]) is gap
    assert _prefer_nesting(mass, [fce, mass, gap]) is gap
    far = fit("backlash", 0.95)
    assert _prefer_nesting(fce, [fce, mass, far]) is fce
    spring = fit("cable_spring", 0.99)
    assert _prefer_nesting(spring, [spring, gap]) is spring
    # outside the tie, a backlash whose model beats the leader's own k-step prediction
    # held out (CandidateFit.beats) is named first; beating the mass alone does not put
    # it before a gain
    from dataclasses import replace
    both = replace(far, beats=("payload_mass", "force_constant_error"))
    assert _prefer_nesting(fce, [fce, mass, both]) is both
    only_mass = replace(far, beats=("payload_mass",))
    assert _prefer_nesting(fce, [fce, mass, only_mass]) is fce
    assert _prefer_nesting(mass, [mass, only_mass]) is only_mass
    assert _prefer_nesting(spring, [spring, both]) is spring
    found = [Finding(effect="backlash", parameters={}, alternatives=(), where={},
                     fit_before={}, fit_after={}, evidence="")]
    assert _confounded("force_constant_error", found)
    assert _confounded("payload_mass", found)
    assert not _confounded("cable_spring", found)


def test_finding_parameters_for_its_effect_and_its_equal_alternatives():
    from fricq.diagnose.pipeline import Finding

    f = Finding(effect="force_constant_error", parameters={"scale": 0.9},
                alternatives=("payload_mass",), where={}, fit_before={}, fit_after={},
                evidence="", alternative_parameters={"payload_mass": {"delta_M": 0.3}})
    assert f.parameters_for("force_constant_error") == {"scale": 0.9}
    assert f.parameters_for("payload_mass") == {"delta_M": 0.3}
    assert f.parameters_for("cable_spring") is None


def test_null_case_reports_nothing_missing_with_evidence():
    result, _ = _diagnosis("B0")
    assert result.verdict == "nothing_missing"
    assert result.findings == ()
    assert result.evidence["floor_ratio"] < 1.25
    assert "cable_spring" in result.minimum_detectable


@pytest.mark.parametrize(("case", "effect", "param"), [
    ("B4", "cable_spring", "k"),
    ("B7", "actuator_delay", "delay"),
    ("B9", "force_constant_error", "scale"),
])
def test_concealed_effect_is_named_with_its_parameter_within_30_percent(case, effect, param):
    result, truth = _diagnosis(case)
    found = _named(result, effect)
    assert found is not None, [f.effect for f in result.findings]
    if found.effect == effect:
        true = truth["parameters"][param]
        # 30 %: the benchmark's target; for the scale factor it is the error 1 - scale
        if param == "scale":
            assert abs((1 - found.parameters[param]) - (1 - true)) <= 0.3 * (1 - true)
        else:
            assert abs(found.parameters[param] - true) <= 0.3 * abs(true)
    assert found.fit_after["kstep_100ms_pct"] >= found.fit_before["kstep_100ms_pct"] - 0.05


def test_presliding_is_named_with_sigma0_within_a_factor_of_2():
    result, truth = _diagnosis("B2")
    found = _named(result, "presliding")
    assert found is not None, [f.effect for f in result.findings]
    true = truth["parameters"]["sigma0"]
    assert 0.5 * true <= found.parameters["sigma0"] <= 2.0 * true
    assert found.where["segment_type"] == "stick"
    # the null's own stiff bristles (Fc/sigma0 a third of a count) are in the rigid
    # reference: no creep of a count or more beats them held out (gate G2)
    null, _ = _diagnosis("B0")
    fit = null.candidates["presliding"]
    assert not fit["gates"]["cross_validation"]


def test_rail_tilt_is_reported_as_ambiguous_with_asymmetric_coulomb():
    # on cart data a constant force is an asymmetric Coulomb level, which the baseline
    # already holds: the offset is reported as evidence, ambiguous, never as a finding
    result, truth = _diagnosis("B5")
    assert _named(result, "rail_tilt") is None
    offset = result.evidence["coulomb_offset"]
    assert "ambiguous" in offset["note"] and "tilt" in offset["note"]
    # the baseline's own asymmetry (0.025 N) is part of the offset: 30 % tolerance
    assert offset["force_N"] == pytest.approx(truth["parameters"]["force"], rel=0.3)


def test_json_contract_has_the_documented_keys():
    result, _ = _diagnosis("B4")
    data = json.loads(json.dumps(result.to_dict()))
    assert data["verdict"] in ("nothing_missing", "explained", "unexplained")
    assert set(data["baseline"]) >= {"model", "fit"}
    for f in data["findings"]:
        assert set(f) >= {"effect", "parameters", "alternatives", "where", "fit_before",
                          "fit_after", "evidence"}
    assert isinstance(data["minimum_detectable"], dict)


def test_diagnose_rejects_a_log_without_rod_angle():
    t = np.arange(0, 10, 1e-3)
    rec = Recording(t=t, i=np.zeros_like(t), x=np.sin(t), source="plain.csv")
    with pytest.raises(InputError, match="rod angle"):
        diagnose(rec, RIG, n_boot=0)


def test_generator_cases_are_all_known_effects():
    for case in CASES.values():
        assert case.effect is None or case.effect in EFFECTS


def test_cli_writes_json_and_text_account(tmp_path, capsys):
    rec, _ = generate("B4", seed=5, duration=40.0)
    log = tmp_path / "b4.csv"
    rec.to_frame()[["t", "i", "x", "theta"]].to_csv(log, index=False)
    rig = tmp_path / "rig.toml"
    rig.write_text(dump_rig(RIG))
    out = tmp_path / "d.json"
    code = main(["diagnose", str(log), "--rig", str(rig), "--boot", "2", "--json", str(out),
                 "--plots", str(tmp_path / "fig"), "--report", str(tmp_path / "r.md")])
    text, _ = capsys.readouterr()
    assert code == 0
    assert "leaves out" in text or "Nothing is missing" in text
    data = json.loads(out.read_text())
    assert data["verdict"] in ("nothing_missing", "explained", "unexplained")
    assert (tmp_path / "fig" / "diagnose_residual_map.png").exists()


def test_cli_bad_input_is_one_line_error_without_traceback(tmp_path, capsys):
    code = main(["diagnose", str(tmp_path / "absent.csv")])
    _, err = capsys.readouterr()
    assert code != 0
    assert err.startswith("error:") and "Traceback" not in err and err.count("\n") == 1


def test_ljung_box_accepts_white_noise_and_rejects_an_ar1_sequence():
    from fricq.diagnose.pipeline import ljung_box

    rng = np.random.default_rng(0)
    white = rng.normal(size=2000)
    ar = np.zeros(2000)
    for k in range(1, 2000):
        ar[k] = 0.5 * ar[k - 1] + white[k]
    assert ljung_box(white, lags=10)[1] > 0.01
    assert ljung_box(ar, lags=10)[1] < 1e-6
