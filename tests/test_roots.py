"""Data-root resolution: synthetic by default, a real root from params or nuPlan's variables."""

import pytest

from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.roots import DataConfig, resolve_roots


def _cfg(tmp_path, real=None):
    return DataConfig(
        nuplan_root=real,
        synthetic_root=str(tmp_path / "syn"),
        maps_version="nuplan-maps-v1.0",
        db_glob="nuplan-v1.1/splits/*/*.db",
    )


def _make_db(root, split="mini", name="a.db"):
    d = root / "nuplan-v1.1" / "splits" / split
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(b"")
    return d / name


def test_synthetic_root_by_default(tmp_path):
    db = _make_db(tmp_path / "syn")
    roots = resolve_roots(_cfg(tmp_path), env={})
    assert roots.synthetic and roots.db_files == (db,) and roots.maps_root == tmp_path / "syn" / "maps"


def test_params_root_beats_environment(tmp_path):
    db = _make_db(tmp_path / "real")
    _make_db(tmp_path / "env")
    roots = resolve_roots(_cfg(tmp_path, str(tmp_path / "real")), env={"NUPLAN_DATA_ROOT": str(tmp_path / "env")})
    assert not roots.synthetic and roots.db_files == (db,)


def test_nuplan_variables_are_honoured(tmp_path):
    _make_db(tmp_path / "env")
    other = _make_db(tmp_path / "elsewhere", name="b.db")
    env = {
        "NUPLAN_DATA_ROOT": str(tmp_path / "env"),
        "NUPLAN_MAPS_ROOT": str(tmp_path / "m"),
        "NUPLAN_DB_FILES": str(other.parent),
    }
    roots = resolve_roots(_cfg(tmp_path), env=env)
    assert roots.data_root == tmp_path / "env" and roots.maps_root == tmp_path / "m"
    assert roots.db_files == (other,)


def test_missing_root_and_empty_root_are_clear_errors(tmp_path):
    with pytest.raises(NuPlanFormatError, match="run the synth stage"):
        resolve_roots(_cfg(tmp_path), env={})
    (tmp_path / "syn").mkdir()
    with pytest.raises(NuPlanFormatError, match="no log databases"):
        resolve_roots(_cfg(tmp_path), env={})
