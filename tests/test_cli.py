"""The command line: help on every subcommand, the emulate job, and its refusals."""
from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from tescharge.cli import build_parser, main


def _subcommands():
    parser = build_parser()
    action = next(a for a in parser._actions if a.dest == "command")
    return sorted(action.choices)


def test_top_level_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in _subcommands():
        assert name in out


@pytest.mark.parametrize("name", _subcommands())
def test_every_subcommand_has_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    assert "usage: tescharge " + name in capsys.readouterr().out


def test_console_script_is_installed():
    out = subprocess.run([sys.executable, "-m", "tescharge.cli", "emulate", "--help"],
                         capture_output=True, text=True, check=True).stdout
    assert "--charge-setpoint" in out


def test_emulate_takes_a_per_night_charge_table(tmp_path, capsys):
    table = tmp_path / "commissioning.csv"
    table.write_text("date,charge_setpoint_c\n2025-07-22,6.0\n2025-07-23,11.0\n")
    out = tmp_path / "emu.parquet"
    code = main(["emulate", "--start", "2025-07-22", "--end", "2025-07-23", "--spinup-days", "1",
                 "--charge-setpoint", str(table), "--out", str(out), "--no-progress"])
    assert code == 0
    daily = pd.read_csv(out.with_name("emu.daily.csv"), index_col=0)
    assert abs(daily.loc["2025-07-22", "t_tes_start_c"] - 6.0) < 0.5
    assert abs(daily.loc["2025-07-23", "t_tes_start_c"] - 11.0) < 0.5


@pytest.mark.parametrize(
    "content, message",
    [
        ("", "empty; expected a header 'date,charge_setpoint_c'"),
        ("day,setpoint\n2025-07-22,6\n", "row 1 must be the header 'date,charge_setpoint_c'"),
        ("date,charge_setpoint_c\n", "a header but no rows"),
        ("date,charge_setpoint_c\n2025-07-22,6\n2025-07-23,cold\n",
         "row 3, column charge_setpoint_c: 'cold' is not a number"),
        ("date,charge_setpoint_c\n22/07/2025,6\n", "row 2, column date: '22/07/2025' is not a date"),
        ("date,charge_setpoint_c\n2025-07-22,6,1\n", "row 2 has 3 field(s), the header 2"),
        ("date,charge_setpoint_c\n2025-07-22,6\n2025-07-22,7\n", "row 3: date 2025-07-22 is given twice"),
        ("date,charge_setpoint_c\n2025-07-22,6\n", "no value for 1 simulated day(s), first 2025-07-23"),
        ("date,charge_setpoint_c\n2025-07-22,6\n2025-07-23,15\n",
         "charge setpoint 15.0 C for 2025-07-23 is outside the tank's 5-13 C"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "not a text file"),
    ],
)
def test_emulate_names_what_is_wrong_in_a_charge_table(content, message, tmp_path, capsys):
    table = tmp_path / "t.csv"
    if isinstance(content, bytes):
        table.write_bytes(content)
    else:
        table.write_text(content)
    with pytest.raises(SystemExit) as exc:
        main(["emulate", "--start", "2025-07-22", "--end", "2025-07-23", "--spinup-days", "0", "--no-progress",
              "--charge-setpoint", str(table), "--out", str(tmp_path / "x.parquet")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert str(table) in err or "simulated day" in err or "outside the tank" in err
    assert "Traceback" not in err


def test_emulate_writes_parquet_and_daily_csv(tmp_path, capsys):
    out = tmp_path / "emu" / "two_days.parquet"
    code = main(["emulate", "--start", "2025-07-22", "--end", "2025-07-23", "--spinup-days", "1",
                 "--charge-setpoint", "7.5", "--seed", "2", "--out", str(out), "--no-progress"])
    assert code == 0
    bas = pd.read_parquet(out)
    assert len(bas) == 2 * 288
    assert str(bas.index.tz) == "Asia/Seoul"
    assert bas.attrs["charge_setpoint_c"] == 7.5
    daily = pd.read_csv(out.with_name("two_days.daily.csv"), index_col=0)
    assert list(daily.index) == ["2025-07-22", "2025-07-23"]
    assert (daily["t_tes_start_c"] - 7.5).abs().max() < 0.5
    printed = capsys.readouterr().out
    assert "building coil energy per operating day" in printed
    assert "wrote" in printed


@pytest.mark.parametrize(
    "args, message",
    [
        (["--charge-setpoint", "14"], "charge setpoint 14.0 C for 2025-07-22 is outside the tank's 5-13 C"),
        (["--charge-setpoint", "warm"], "not a temperature in C nor a .csv charge table: 'warm'"),
        (["--charge-setpoint", "no/such/table.csv"], "charge table no/such/table.csv: cannot be read"),
        (["--start", "2025-07-25"], "--end 2025-07-23 is before --start 2025-07-25"),
        (["--weather", "atlantis"], "atlantis"),
        (["--weather", "seoul-2018", "--start", "2018-11-30", "--end", "2018-12-02"],
         "2018-12-03 00:00 (end exclusive) is outside the available period"),
        (["--out", "x.csv"], "--out must end in .parquet"),
        (["--weather", "no/such/file.epw"], "EPW file not found: no/such/file.epw"),
    ],
)
def test_emulate_refuses_bad_arguments(args, message, tmp_path, capsys):
    base = {"--start": "2025-07-22", "--end": "2025-07-23", "--out": str(tmp_path / "x.parquet")}
    argv = ["emulate", "--no-progress", "--spinup-days", "0"]
    given = dict(zip(args[::2], args[1::2]))
    for k, v in {**base, **given}.items():
        argv += [k, v]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


@pytest.mark.parametrize("argv", [["season"], ["plan", "--date", "2025-08-20"], ["study", "season"],
                                  ["emulate", "--start", "2025-07-01", "--end", "2025-07-01"]])
def test_an_output_that_cannot_be_written_is_refused_before_any_work(argv, tmp_path, capsys, monkeypatch):
    """A file where a folder is asked for (or a file under a file), refused at once with exit 2 - nothing is
    emulated, calibrated or solved first (the calibration and the emulator are made to fail if they start)."""
    import tescharge.emulator as emu
    import tescharge.planning.calibration as cal

    def boom(*a, **k):
        raise AssertionError("work started before the output was checked")

    monkeypatch.setattr(cal, "calibrated_submodels", boom)
    monkeypatch.setattr(emu, "emulate_period", boom)
    blocker = tmp_path / "taken"
    blocker.write_text("x")
    out = str(blocker / "z.parquet") if argv[0] == "emulate" else str(blocker)
    with pytest.raises(SystemExit) as err:
        main([*argv, "--out", out])
    assert err.value.code == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_an_unwritable_cache_folder_costs_the_cache_not_the_run(tmp_path, monkeypatch, caplog):
    from tescharge.planning import datasets

    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("x")
    monkeypatch.setenv("TESCHARGE_CACHE_DIR", str(blocker))
    frame = datasets.emulated_season("2025-07-14", "2025-07-14", spinup_days=1)
    assert len(frame) == 288
    assert any("could not write the emulation cache" in r.getMessage() for r in caplog.records)


def test_every_error_the_package_means_is_a_tescharge_error():
    import tescharge
    from tescharge.cli import CliError
    from tescharge.emulator import EmulatorError
    from tescharge.planning.config import ConfigError
    from tescharge.surrogates.base import NotFittedError
    from tescharge.weather import WeatherError, load_weather

    for cls in (CliError, ConfigError, EmulatorError, NotFittedError, WeatherError):
        assert issubclass(cls, tescharge.TeschargeError), cls
    with pytest.raises(tescharge.TeschargeError, match="unknown weather source"):
        load_weather("no-such-place")


def test_an_unexpected_error_is_reported_as_a_bug_without_a_traceback(monkeypatch, capsys, tmp_path):
    import tescharge.planning.plan as plan_mod

    def broken(*a, **k):
        raise TypeError("an internal slip")

    monkeypatch.setattr(plan_mod, "plan", broken)
    with pytest.raises(SystemExit) as err:
        main(["plan", "--date", "2025-08-20", "--out", str(tmp_path)])
    assert err.value.code == 3
    text = capsys.readouterr().err
    assert "internal error: TypeError: an internal slip" in text and "bug" in text and "Traceback" not in text
    with pytest.raises(TypeError):  # --verbose keeps the traceback for the report
        main(["--verbose", "plan", "--date", "2025-08-20", "--out", str(tmp_path)])
