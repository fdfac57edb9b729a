"""One reader of rig, mapping and model files: the same failure, the same line, every kind."""

import os

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fricq._files import read_text_file, read_toml_file
from fricq.compensate.model import read_model_file
from fricq.errors import RigError
from fricq.io.mapping import load_mapping
from fricq.rig import load_rig

READERS = {"rig": load_rig, "mapping": load_mapping, "model": read_model_file}


@pytest.mark.parametrize("what", sorted(READERS))
def test_each_kind_of_file_fails_the_same_way(tmp_path, what):
    read = READERS[what]
    missing = tmp_path / "none.toml"
    with pytest.raises(RigError) as info:
        read(missing)
    assert str(info.value) == (f"{missing}: cannot read {what} file "
                               "(No such file or directory)")
    with pytest.raises(RigError, match=f"{tmp_path}: not a regular file"):
        read(tmp_path)
    latin = tmp_path / "latin.toml"
    latin.write_bytes("[rig]\nname = 'caf\xe9'\n".encode("latin-1"))
    with pytest.raises(RigError) as info:
        read(latin)
    assert str(info.value) == (f"{latin}: not UTF-8 text (byte 0xe9 at offset 17); a {what} "
                               "file is UTF-8 text")
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig\n")
    with pytest.raises(RigError, match=f"{bad}: not valid TOML"):
        read(bad)


def test_a_size_limit_is_checked_before_reading(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# pad\n" * 99 + "a = 1\n")
    with pytest.raises(RigError, match="600 bytes: too large for a mapping file"):
        read_text_file(big, "mapping", max_bytes=599)
    assert read_toml_file(big, "mapping", max_bytes=600) == {"a": 1}


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads files without permission")
def test_an_unreadable_file_names_the_reason(tmp_path):
    p = tmp_path / "locked.toml"
    p.write_text("a = 1\n")
    p.chmod(0)
    with pytest.raises(RigError, match="cannot read rig file \\(Permission denied\\)"):
        read_toml_file(p, "rig")


@given(st.binary(max_size=200))
def test_any_bytes_give_tables_or_one_rig_error(tmp_path_factory, raw):
    p = tmp_path_factory.mktemp("t") / "x.toml"
    p.write_bytes(raw)
    try:
        assert isinstance(read_toml_file(p, "rig"), dict)
    except RigError as err:
        assert "\n" not in str(err).split(": ", 1)[0]


def test_stated_keys_are_the_tables_keys_the_file_gives(tmp_path):
    from fricq.rig import stated_keys

    p = tmp_path / "rig.toml"
    p.write_text("[mechanics]\nM = 1.0\n[sensors]\nx_resolution = 1e-5\nsample_time = 1e-3\n")
    assert stated_keys(p) == {"mechanics.M", "sensors.x_resolution", "sensors.sample_time"}
    assert stated_keys(None) == frozenset()
    with pytest.raises(RigError, match="cannot read rig file"):
        stated_keys(tmp_path / "none.toml")
