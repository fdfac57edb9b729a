"""ROS 1 and ROS 2 bags written by others: compression, fallbacks, time bases, rejections."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fricq.errors import DataWarning, InputError
from fricq.io import inspect_log, parse_mapping, read_log, rosbag

from .conftest import digest

TURTLE = parse_mapping(
    {
        "signals": {
            "i": "/turtle1/cmd_vel:linear.x",
            "x": "/turtle1/pose:x",
            "theta": "/turtle1/pose:theta",
            "xdot": "/turtle1/pose:linear_velocity",
        }
    }
)
R2 = "rosbag2/rosbag2_py/test/resources"
T2 = "rosbag2/rosbag2_tests/resources"


def _quiet(path, mapping):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return read_log(path, mapping)


@pytest.fixture(scope="module")
def turtle_plain():
    from .conftest import third_party

    return _quiet(third_party("rosbag1/example.bag"), TURTLE)


@pytest.mark.parametrize("name", ["example-bz2.bag", "example-lz4.bag"])
def test_compressed_ros1_bags_read_like_the_plain_one(copy_of, turtle_plain, name) -> None:
    rec = _quiet(copy_of(f"rosbag1/{name}"), TURTLE)
    for k, v in turtle_plain.signals().items():
        np.testing.assert_array_equal(getattr(rec, k), v)


def test_turtlesim_bag_merges_pose_and_cmd_vel(turtle_plain) -> None:
    rec = turtle_plain
    assert rec.meta["time_base"] == "log"  # turtlesim messages carry no header
    assert 600 < rec.n_samples <= 1344  # pose samples within the cmd_vel span, minus gaps
    assert rec.meta["gaps"], "cmd_vel stops for ~1 s stretches: reported as gaps"
    assert np.all(np.diff(rec.t) > 0)
    assert np.all((rec.theta > -np.pi) & (rec.theta <= np.pi))
    assert 0 < rec.x.min() < rec.x.max() < 11.1  # turtlesim's world is 11 x 11


def test_unsorted_chunks_are_read_in_time_order(copy_of) -> None:
    inv = inspect_log(copy_of("rosbag1/example-unsorted-chunks.bag"))
    (foo,) = inv.channels
    assert (foo.name, foo.type, foo.count) == ("foo", "std_msgs/msg/String", 3)


def test_inspect_lists_turtlesim_topics_and_suggests_a_mapping(copy_of) -> None:
    p = copy_of("rosbag1/example.bag")
    before = digest(p)
    inv = inspect_log(p)
    pose = next(c for c in inv.channels if c.name == "/turtle1/pose")
    assert (pose.type, pose.count) == ("turtlesim/msg/Pose", 1344)
    assert pose.rate == pytest.approx(62.5, rel=0.01)
    assert "theta" in pose.fields
    text = inv.suggest_mapping()
    assert 'x = "/turtle1/pose:x"' in text
    assert parse_mapping(__import__("tomllib").loads(text))
    assert digest(p) == before


def test_zero_header_stamps_fall_back_to_log_time_with_a_warning(copy_of) -> None:
    p = copy_of("rosbag1/fake_sensors_sample.bag")
    m = parse_mapping(
        {
            "signals": {
                "i": "/my_temperature:temperature",
                "x": "/my_magnetic_field:magnetic_field.x",
            }
        }
    )
    with pytest.warns(DataWarning, match="header stamps of .* are all zero; using log time"):
        rec = read_log(p, m)
    assert rec.meta["time_base"] == "log" and rec.n_samples >= 9
    forced = parse_mapping({**{"signals": m.signals}, "options": {"time": "header"}})
    with pytest.raises(InputError, match="header stamps that are all zero; use time = 'log'"):
        read_log(p, forced)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_folder_read_short_of_metadata_falls_back_to_the_storage_file(
    copy_of, storage, monkeypatch
) -> None:
    p = copy_of(f"{R2}/{storage}/convert_a")
    m = parse_mapping(
        {"signals": {"i": "b_basictypes:float64_value", "x": "b_basictypes:int32_value"}}
    )
    if storage == "sqlite3":
        # the sqlite3 twin embeds no definitions and test_msgs is no standard type
        with pytest.raises(InputError, match="'test_msgs/msg/BasicTypes' is neither defined"):
            read_log(p, m)
        return
    rec = read_log(p, m)  # the bulk reader reads the storage file itself
    assert rec.n_samples == 50 and rec.meta["decode"] == "bulk"
    monkeypatch.setattr(rosbag, "BULK_DECODE", False)
    slow = read_log(p, m)
    assert slow.meta["decode"] == "message"
    assert any("storage file" in n for n in slow.meta["notes"])
    for k, v in rec.signals().items():
        np.testing.assert_array_equal(getattr(slow, k), v)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_talker_inventory_counts_what_metadata_promises(copy_of, storage) -> None:
    p = copy_of(f"{R2}/{storage}/talker")
    before = digest(p)
    inv = inspect_log(p)
    counts = {c.name: c.count for c in inv.channels}
    assert counts == {"/parameter_events": 0, "/rosout": 10, "/topic": 10}
    assert digest(p) == before  # no -shm/-wal side files appeared


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_cdr_test_bag_reads_basic_types(copy_of, storage) -> None:
    m = parse_mapping(
        {"signals": {"i": "/test_topic:float64_value", "x": "/test_topic:int32_value"}}
    )
    rec = read_log(copy_of(f"{T2}/{storage}/cdr_test"), m, min_samples=3)
    assert rec.n_samples == 3 and rec.meta["format"] == "rosbag"


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_wrong_rmw_bag_is_rejected(copy_of, storage) -> None:
    m = parse_mapping(
        {"signals": {"i": "/test_topic:float64_value", "x": "/test_topic:int32_value"}}
    )
    with pytest.raises(InputError, match="unsupported serialisation format 'wrong_format'"):
        read_log(copy_of(f"{T2}/{storage}/wrong_rmw_test"), m)


@pytest.mark.parametrize(
    "rel", ["rosbag1/no-messages.bag", "rosbag2/ros2bag/test/resources/empty_bag"]
)
def test_zero_message_bags_are_rejected(copy_of, rel) -> None:
    with pytest.raises(InputError, match="the bag holds 0 messages"):
        read_log(copy_of(rel), TURTLE)


def test_empty_bag_file_is_rejected(copy_of) -> None:
    with pytest.raises(InputError, match=r"empty-file.bag: file is empty \(0 bytes\)$"):
        read_log(copy_of("rosbag1/empty-file.bag"), TURTLE)


def test_truncated_ros1_bag_is_rejected(copy_of) -> None:
    p = copy_of("rosbag1/example.bag")
    cut = p.with_name("cut.bag")
    cut.write_bytes(p.read_bytes()[:400_000])
    with pytest.raises(InputError, match="cut.bag: truncated or damaged bag"):
        read_log(cut, TURTLE)


def test_missing_topic_and_field_name_what_exists(copy_of) -> None:
    p = copy_of("rosbag1/example.bag")
    bad_topic = parse_mapping(
        {"signals": {"i": "/turtle3/cmd_vel:linear.x", "x": "/turtle1/pose:x"}}
    )
    with pytest.raises(
        InputError, match=r"topic '/turtle3/cmd_vel' \(for i\) not in the log \(topics: /rosout"
    ):
        read_log(p, bad_topic)
    bad_field = parse_mapping(
        {"signals": {"i": "/turtle1/cmd_vel:linear.w", "x": "/turtle1/pose:x"}}
    )
    with pytest.raises(InputError, match=r"linear has no 'w' \(has: x, y, z\)"):
        read_log(p, bad_field)
    array_field = parse_mapping(
        {"signals": {"i": "/turtle1/cmd_vel:linear", "x": "/turtle1/pose:x"}}
    )
    with pytest.raises(InputError, match="is not a number"):
        read_log(p, array_field)


def test_a_bag_needs_a_mapping(copy_of) -> None:
    with pytest.raises(InputError, match=r"a mapping is needed .*fricq inspect LOG"):
        read_log(copy_of("rosbag1/example.bag"))


# ------------------------------------------------------------------ damaged bags (issue 18)

TALKER = parse_mapping({"signals": {"i": "/rosout:level", "x": "/rosout:line"}})


def _first_ros1_chunk(path):
    """Byte range of the compressed data of the first chunk of a ROS 1 bag."""
    from fricq.io._bulk_storage import _ros1_index, _ros1_record

    pos, _ = _ros1_index(path).chunks[0]
    with path.open("rb") as fh:
        _, data, end = _ros1_record(fh, pos, path.stat().st_size)
    return end - len(data), end


def _one_line(err: pytest.ExceptionInfo, path) -> str:
    text = str(err.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


@pytest.mark.parametrize("name", ["example-bz2.bag", "example-lz4.bag"])
def test_a_corrupt_compressed_ros1_chunk_names_the_chunk(copy_of, name) -> None:
    p = copy_of(f"rosbag1/{name}")
    start, end = _first_ros1_chunk(p)
    raw = bytearray(p.read_bytes())
    mid = (start + end) // 2
    raw[mid : mid + 64] = bytes(64)
    p.write_bytes(bytes(raw))
    for bulk in (True, False):  # the bulk reader and rosbags both end in one InputError
        rosbag.BULK_DECODE = bulk
        try:
            with pytest.raises(InputError) as err:
                read_log(p, TURTLE)
        finally:
            rosbag.BULK_DECODE = True
        text = _one_line(err, p)
        if bulk:
            assert "chunk at byte" in text and "cannot decompress" in text, text


def test_a_zeroed_ros1_index_block_is_an_input_error(copy_of) -> None:
    p = copy_of("rosbag1/example.bag")
    raw = bytearray(p.read_bytes())
    raw[-4096:] = bytes(4096)  # the index section: connection and chunk-info records
    p.write_bytes(bytes(raw))
    with pytest.raises(InputError) as err:
        read_log(p, TURTLE)
    assert "truncated or damaged bag" in _one_line(err, p)


def _mcap_chunk_start(path):
    from fricq.io._bulk_storage import mcap_topics

    _, summary = mcap_topics(path)
    ci = min(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    return ci.chunk_start_offset, ci.chunk_length


def test_a_zstd_corrupt_mcap_chunk_names_the_chunk(copy_of) -> None:
    p = copy_of(f"{R2}/mcap/talker")
    f = next(p.glob("*.mcap"))
    start, length = _mcap_chunk_start(f)
    raw = bytearray(f.read_bytes())
    raw[start + length // 2 : start + length // 2 + 32] = bytes(32)
    f.write_bytes(bytes(raw))
    with pytest.raises(InputError) as err:
        read_log(p, TALKER)
    text = _one_line(err, p)
    assert f"chunk at byte {start}" in text and "damaged" in text


def test_a_huge_record_length_in_a_ros2_mcap_is_refused_before_allocating(copy_of) -> None:
    p = copy_of(f"{R2}/mcap/talker")
    f = next(p.glob("*.mcap"))
    raw = bytearray(f.read_bytes())
    start, _ = _mcap_chunk_start(f)
    raw[start + 1 : start + 9] = (2**62).to_bytes(8, "little")  # the chunk's record length
    f.write_bytes(bytes(raw))
    for bulk in (True, False):
        rosbag.BULK_DECODE = bulk
        try:
            with pytest.raises(InputError) as err:
                read_log(p, TALKER)
        finally:
            rosbag.BULK_DECODE = True
        text = _one_line(err, p)
        assert f"byte {start}" in text and "MemoryError" not in text
    with pytest.raises(InputError):
        inspect_log(p)


def test_a_metadata_yaml_that_is_a_directory_is_refused(copy_of) -> None:
    p = copy_of(f"{R2}/sqlite3/talker")
    (p / "metadata.yaml").unlink()
    (p / "metadata.yaml").mkdir()
    for call in (lambda: read_log(p, TALKER), lambda: inspect_log(p)):
        with pytest.raises(InputError, match="metadata.yaml in the bag folder is not a regular"):
            call()


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_bag_under_a_folder_with_uri_characters_opens_as_a_path(
    copy_of, tmp_path, storage
) -> None:
    import shutil

    src = copy_of(f"{R2}/{storage}/talker")
    odd = tmp_path / "run #3?x=1%20" / "talker"
    shutil.copytree(src, odd)
    before = digest(odd)
    counts = {c.name: c.count for c in inspect_log(odd).channels}
    assert counts["/rosout"] == 10
    if storage == "mcap":  # the sqlite3 twin's embedded Log definition is a stub
        for bulk in (True, False):
            rosbag.BULK_DECODE = bulk
            try:
                assert read_log(odd, TALKER, min_samples=2).n_samples >= 2
            finally:
                rosbag.BULK_DECODE = True
    assert digest(odd) == before


def test_inspect_says_which_topics_take_the_bulk_path(copy_of) -> None:
    inv = inspect_log(copy_of("rosbag1/example.bag"))
    decode = {c.name: c.decode for c in inv.channels}
    assert decode["/turtle1/pose"] == "bulk"
    # rosout messages carry strings of varying length: their layout varies
    assert decode["/rosout"].startswith("per message: payload size varies")
    assert "/turtle1/pose decoding: bulk" in inv.to_text()


def test_mutated_bags_only_ever_raise_fricq_errors(copy_of) -> None:
    """A small deterministic mutation run (the full one is benchmarks/fuzz_readers.py)."""
    import random

    from fricq.errors import FricqError

    warnings.simplefilter("ignore", DataWarning)  # gaps in what survives a mutation
    rng = random.Random(17)
    seeds = [("rosbag1/example-lz4.bag", TURTLE), (f"{R2}/mcap/talker", TALKER),
             (f"{R2}/sqlite3/talker", TALKER), ("rosbag1/example-bz2.bag", TURTLE)]
    for rel, mapping in seeds:
        for _ in range(6):
            p = copy_of(rel)
            f = next(p.glob("*.[dm][bc]*")) if p.is_dir() else p
            raw = bytearray(f.read_bytes())
            at = rng.randrange(len(raw))
            kind = rng.choice(["flip", "zero", "cut"])
            if kind == "flip":
                raw[at] ^= 0xFF
            elif kind == "zero":
                raw[at : at + 256] = bytes(len(raw[at : at + 256]))
            else:
                del raw[at:]
            f.write_bytes(bytes(raw))
            for call, args in ((read_log, (p, mapping)), (inspect_log, (p,))):
                try:
                    call(*args)
                except FricqError as err:
                    assert "\n" not in str(err)
            import shutil

            shutil.rmtree(p) if p.is_dir() else p.unlink()
