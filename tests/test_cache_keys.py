"""Caches are keyed on content: a weather file edited in place gets new keys for every cache built from it."""
from __future__ import annotations

import shutil

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge.planning import datasets
from tescharge.planning.calibration import calibration_key
from tescharge.planning.config import load_config
from tescharge.studies.oracle import oracle_key
from tescharge.studies.season import run_digest
from tescharge.weather import SEOUL_TMYX_FILE


def _keys(path):
    from tescharge.emulator import BuildingConfig

    return (datasets.emulation_key(weather=str(path))[1], calibration_key(str(path))[1],
            oracle_key(str(path), "2025-07-01", "2025-07-02", seed=0, spinup_days=1, config=BuildingConfig(),
                       tolerance_min=5.0, resolution_k=0.05)[1],
            run_digest(str(path), load_config())[1])


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(row=st.integers(0, 8759), field=st.sampled_from([6, 7, 8, 13, 21]), delta=st.sampled_from(["0.1", "1", "-2"]))
def test_editing_a_weather_file_in_place_changes_every_key(tmp_path_factory, row, field, delta):
    folder = tmp_path_factory.mktemp("w")
    path = folder / "site.epw"
    shutil.copyfile(SEOUL_TMYX_FILE, path)
    before = _keys(path)
    lines = path.read_text(encoding="latin-1").splitlines(keepends=True)
    cells = lines[8 + row].split(",")
    cells[field] = f"{float(cells[field]) + float(delta):.1f}"
    lines[8 + row] = ",".join(cells)
    path.write_text("".join(lines), encoding="latin-1")
    after = _keys(path)
    assert all(a != b for a, b in zip(before, after))
    shutil.copyfile(SEOUL_TMYX_FILE, path)  # the same bytes again: the same keys
    assert _keys(path) == before


def test_named_sources_are_keyed_by_the_package_files():
    assert datasets.weather_file_digest("seoul-tmyx") == "" == datasets.weather_file_digest("seoul-2018")
    assert datasets.emulation_key()[1] == datasets.emulation_key(weather="seoul-tmyx")[1]


@settings(max_examples=3, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["empty", "truncated", "garbage"]))
def test_a_corrupted_emulation_cache_is_rebuilt(tmp_path_factory, monkeypatch, kind):
    cache = tmp_path_factory.mktemp("cache")
    monkeypatch.setenv("TESCHARGE_CACHE_DIR", str(cache))
    args = dict(start="2025-07-14", end="2025-07-14", spinup_days=1)
    good = datasets.emulated_season(**args)
    path = cache / f"emulation_{datasets.emulation_key(args['start'], args['end'], spinup_days=1)[1]}.parquet"
    data = path.read_bytes()
    path.write_bytes({"empty": b"", "truncated": data[: len(data) // 2], "garbage": b"PAR1 not parquet" * 64}[kind])
    again = datasets.emulated_season(**args)
    assert again.equals(good)
    import pandas as pd

    assert pd.read_parquet(path).equals(good)  # the cache file was written again, readable
