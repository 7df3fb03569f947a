"""Command line: ``tescharge SUBCOMMAND ...`` (``tescharge SUBCOMMAND --help`` for each)."""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from .errors import TeschargeError


class CliError(TeschargeError):
    """A bad argument; printed as ``tescharge: error: ...`` with exit status 2."""


def _date(text: str):
    import pandas as pd  # imported here: the CLI answers a Ctrl-C with one line from its first tenth of a second

    try:
        return pd.Timestamp(text)
    except (ValueError, TypeError) as exc:
        raise argparse.ArgumentTypeError(f"not a date (YYYY-MM-DD): {text!r}") from exc


def _range(text: str) -> tuple[str, str]:
    """Two dates ``FIRST,LAST``."""
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"not two dates FIRST,LAST: {text!r}")
    return tuple(str(_date(t).date()) for t in parts)


def _charge(text: str) -> float | Path:
    """A charge setpoint [C], or the path of a per-night table (CSV ``date,charge_setpoint_c``)."""
    try:
        return float(text)
    except ValueError:
        if text.lower().endswith(".csv"):
            return Path(text)
        raise argparse.ArgumentTypeError(
            f"not a temperature in C nor a .csv charge table: {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    from .emulator.config import CONVENTIONAL_CHARGE_C

    parser = argparse.ArgumentParser(
        prog="tescharge",
        description="Day-ahead charging temperature of a chilled-water TES tank: "
        "the virtual building, the submodels, the NLP and the studies.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")

    emu = sub.add_parser(
        "emulate",
        help="run the virtual building over a period and write its BAS data (Parquet)",
        description="Run the virtual building (five floors, one 273 m3 stratified tank, night "
        "charging by a heat pump) on real weather and write the 5-min BAS points, the weather and "
        "the hidden truths to a Parquet file, plus a per-day CSV beside it.",
    )
    emu.add_argument("--weather", default="seoul-tmyx",
                     help="seoul-tmyx (default), seoul-2018, a pvlib climate name, or an EPW path")
    emu.add_argument("--start", type=_date, required=True, help="first reported day, YYYY-MM-DD")
    emu.add_argument("--end", type=_date, required=True, help="last reported day (inclusive), YYYY-MM-DD")
    emu.add_argument("--charge-setpoint", type=_charge, default=CONVENTIONAL_CHARGE_C, metavar="C|FILE.csv",
                     help=f"tank charge setpoint every night [C], 5-13 (default {CONVENTIONAL_CHARGE_C:g}, "
                     "conventional operation), or a CSV table 'date,charge_setpoint_c' with the setpoint of "
                     "the night leading into each reported day (spin-up days take the first day's)")
    emu.add_argument("--no-optimal-start", action="store_true",
                     help="start the AHUs at 08:00 whatever the room temperature (default: an optimal "
                     "start pre-cools before occupancy when the morning room air needs it)")
    emu.add_argument("--seed", type=int, default=0, help="seed of sensor noise and occupancy (default 0)")
    emu.add_argument("--spinup-days", type=int, default=7,
                     help="days simulated before --start to settle the building (default 7)")
    emu.add_argument("--out", type=Path, required=True, metavar="FILE.parquet", help="output file")
    emu.add_argument("--no-progress", action="store_true", help="no progress bar")
    emu.set_defaults(func=cmd_emulate)

    pl = sub.add_parser(
        "plan",
        help="plan one day: the warmest charge tonight that keeps tomorrow's tank outlet below the coil limit",
        description="Plan one day from its forecast (the weather file, or a forecast file with --forecast) with "
        "the submodels of --models (a folder of `tescharge calibrate`) or, by default, those calibrated on the "
        "virtual building (cached): writes DIR/plan.json, trajectory.csv, setpoint.csv (for the BAS) and plan.png "
        "(for the operator) and prints a summary. Configuration keys (see tescharge/data/plan_defaults.toml) come "
        "from --config and --set.",
    )
    pl.add_argument("--date", type=_date, required=True, help="the day to serve, YYYY-MM-DD")
    pl.add_argument("--mode", default="fixed", choices=("fixed", "shaping", "robust"), help="default fixed")
    pl.add_argument("--method", default="ipopt", choices=("ipopt", "bisection", "closed-form", "sca", "sqpmethod"),
                    help="default ipopt")
    pl.add_argument("--weather", default="seoul-tmyx",
                    help="weather source (default seoul-tmyx; a typical year serves any year)")
    pl.add_argument("--forecast", type=Path, metavar="FILE.csv",
                    help="a day-ahead forecast file instead of the weather: columns time (ISO 8601 with offset), "
                    "t_oa_c, rh_oa_pct or t_dp_c, ghi_wm2 (optional p_oa_pa); hourly or finer")
    pl.add_argument("--models", type=Path, metavar="DIR",
                    help="a models folder written by `tescharge calibrate` (default: the virtual building's "
                    "calibration on --weather, cached)")
    pl.add_argument("--config", type=Path, metavar="FILE.toml", help="configuration keys (TOML)")
    pl.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                    help="override one configuration key, e.g. --set comfort.upper_k=1.0 (repeatable)")
    pl.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    pl.set_defaults(func=cmd_plan)

    se = sub.add_parser(
        "season",
        help="the main job: every operating day of July-August planned four ways (conventional, fixed, "
        "shaping, robust)",
        description="Plan every day of July and August of the weather's summer (2025 for the typical year; "
        "--start/--end for any other period) with "
        "conventional 6 C charging and the fixed, shaping and robust modes (Ipopt), write the per-day table, "
        "the Fig. 18 and Fig. 15 analogues and summary.json/summary.md, and print the season at a glance. "
        "A killed run resumes from its per-day records (same --out, same configuration and code).",
    )
    se.add_argument("--quick", action="store_true", help="3 operating days at a 15-min planning step")
    se.add_argument("--out", type=Path, default=Path("results/season"), metavar="DIR",
                    help="output folder (default results/season/)")
    se.add_argument("--weather", default="seoul-tmyx", help="weather source (default seoul-tmyx)")
    se.add_argument("--start", type=_date, default=None,
                    help="first day, YYYY-MM-DD (default 1 July of the weather's summer; a typical year serves "
                    "any year)")
    se.add_argument("--end", type=_date, default=None, help="last day, inclusive (default 31 August)")
    se.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                    help="override one planning configuration key (repeatable)")
    se.add_argument("--no-progress", action="store_true", help="no progress bar")
    se.set_defaults(func=cmd_season)

    ca = sub.add_parser(
        "calibrate",
        help="your own building: fit the submodels from a BAS export and write a models folder",
        description="Fit the four submodels (indoor humidity, zone load, coil limit, TES) with the tank's load, "
        "the plate exchanger and the charging limit on a building's BAS data (CSV or Parquet, 1- or 5-min; "
        "`tescharge schema` lists the points), check it first (repairs are listed, bad data refused with "
        "file, column and rows), and write DIR with the models, the robust margins and meta.json. "
        "Plan from it with `tescharge plan --models DIR`.",
    )
    ca.add_argument("--bas", type=Path, required=True, metavar="FILE", help="BAS export (.csv or .parquet)")
    ca.add_argument("--weather", default=None,
                    help="weather source over the BAS period, for the façade irradiance when the BAS has no "
                    "poa_*_wm2 columns (else from its ghi_wm2)")
    ca.add_argument("--building", type=Path, default=None, metavar="FILE.toml",
                    help="the building's nameplate (copy tescharge/data/building_example.toml; default: the "
                    "virtual building's)")
    ca.add_argument("--train", type=_range, default=None, metavar="FIRST,LAST",
                    help="days every submodel is fitted on (default: shares of the data's days)")
    ca.add_argument("--test", type=_range, default=None, metavar="FIRST,LAST",
                    help="days the fits and robust margins are tested on (with --train)")
    ca.add_argument("--out", type=Path, required=True, metavar="DIR", help="models folder to write")
    ca.set_defaults(func=cmd_calibrate)

    sc = sub.add_parser("schema", help="print the BAS points `tescharge calibrate` reads",
                        description="Print the BAS schema: names, units, required or optional, physical ranges.")
    sc.set_defaults(func=cmd_schema)

    st = sub.add_parser(
        "study",
        help="run one study: " + ", ".join(STUDIES),
        description="Run one of the studies of DESIGN.md section 6 and write its tables and figures into --out "
        "(default results/NAME/). Studies: " + ", ".join(STUDIES) + ".",
    )
    st.add_argument("name", metavar="NAME", help="one of: " + ", ".join(STUDIES))
    st.add_argument("--quick", action="store_true", help="the study's quick mode (a few days, coarser step)")
    st.add_argument("--out", type=Path, default=None, metavar="DIR", help="output folder (default results/NAME/)")
    st.add_argument("--scheduler", default=None, metavar="ADDR", help="sensitivity only: a Dask scheduler address")
    st.add_argument("--workers", type=int, default=None, metavar="N", help="sensitivity only: local workers")
    st.set_defaults(func=cmd_study)
    return parser


STUDIES = ("season", "closed_loop", "sensitivity", "solver_benchmark", "submodel_validation", "own_building")
"""Studies ``tescharge study NAME`` runs: each module ``tescharge.studies.NAME`` has ``run(out_dir, quick=...)``."""
STUDY_MODULES = {"closed_loop": "closed_loop_study"}
"""Studies whose runner module is not named after them (``closed_loop`` is the library the runner uses)."""


def _writable_folder(path: Path, label: str | None = None) -> None:
    """Refuse, before any work, an output folder that is a file or cannot be written (created if absent)."""
    import tempfile

    label = label or f"--out {path}"
    if path.exists() and not path.is_dir():
        raise CliError(f"{label} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise CliError(f"{label} cannot be written: {exc.strerror or exc}") from None


def _writable_file(path: Path) -> None:
    """Refuse, before any work, an output file whose path is a folder or whose folder cannot be written."""
    if path.is_dir():
        raise CliError(f"--out {path} is a folder, not a file")
    _writable_folder(path.parent, f"--out {path}: its folder {path.parent}")


def cmd_season(args) -> int:
    from .studies.season import run as run_season
    from .studies.season import table_text

    _writable_folder(args.out)
    try:
        if args.start is not None and args.end is not None and args.end < args.start:
            raise CliError(f"--end {args.end.date()} is before --start {args.start.date()}")
        doc = run_season(args.out, quick=args.quick, weather=args.weather, overrides=args.overrides,
                         progress=not args.no_progress,
                         start=None if args.start is None else str(args.start.date()),
                         end=None if args.end is None else str(args.end.date()))
    except OSError as exc:  # a file the system refuses (the package's own errors are TeschargeErrors: main())
        raise CliError(str(exc)) from exc
    print(table_text(doc))
    print(f"\nwrote {args.out}/: days.csv, records.csv, {', '.join(doc['figures'])}, summary.json, summary.md "
          f"(wall time {doc['wall_s']:.1f} s)")
    return 0


def cmd_study(args) -> int:
    import importlib


    if args.name not in STUDIES:
        raise CliError(f"unknown study {args.name!r}; known studies: {', '.join(STUDIES)}")
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    if args.name != "sensitivity" and (args.scheduler is not None or args.workers is not None):
        logging.getLogger("tescharge.cli").warning("--scheduler/--workers apply to the sensitivity study only; "
                                                   "ignored for %s", args.name)
    module = importlib.import_module(f"tescharge.studies.{STUDY_MODULES.get(args.name, args.name)}")
    out = args.out or Path("results") / args.name
    _writable_folder(out)
    kw = {"scheduler": args.scheduler, "workers": args.workers} if args.name == "sensitivity" else {}
    try:
        doc = module.run(out, quick=args.quick, **kw)
    except OSError as exc:
        raise CliError(str(exc)) from exc
    if args.name == "season":
        from .studies.season import table_text

        print(table_text(doc))
    elif args.name == "closed_loop":
        from .studies.closed_loop_study import table_text as cl_text

        print(cl_text(doc))
    elif args.name == "own_building":
        from .studies.own_building import table_text as ob_text

        print(ob_text(doc))
    wall = doc.get("wall_s") if isinstance(doc, dict) else None
    print(f"\nwrote {out}/" + (f" (wall time {wall:.1f} s)" if isinstance(wall, (int, float)) else ""))
    return 0


def cmd_plan(args) -> int:
    from .planning.config import load_config
    from .planning.plan import plan, summary_text, write_plan

    _writable_folder(args.out)
    try:
        load_config(args.config, args.overrides)
        result = plan(args.date, mode=args.mode, method=args.method, weather=args.weather,
                      overrides=args.overrides, config=args.config, models=args.models, forecast=args.forecast)
    except OSError as exc:
        raise CliError(str(exc)) from exc
    paths = write_plan(result, args.out)
    print(summary_text(result))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0 if result.status != "failed" else 1


def cmd_calibrate(args) -> int:
    from .planning.own_building import calibrate

    if (args.train is None) != (args.test is None):
        raise CliError("give both --train and --test, or neither")
    _writable_folder(args.out)
    t = time.perf_counter()
    try:
        models = calibrate(args.bas, args.weather, building=args.building, train=args.train, test=args.test,
                           out=args.out)
    except OSError as exc:
        raise CliError(str(exc)) from exc
    meta = models.meta
    chk = meta["checks"]
    print(f"calibrated on {chk['period'][0]}..{chk['period'][1]}: {chk['operating_days']} operating days, "
          f"nightly charges spanning {chk['charge_span_k']:.1f} K")
    for n in chk["notes"]:
        print(f"  note: {n}")
    for w in chk["warnings"]:
        print(f"  WARNING: {w}")
    tl = meta["fit"].get("tank_load") or {}
    if tl:
        print(f"  tank load: daily CV(RMSE) {tl.get('daily_cvrmse_pct', float('nan')):.1f} % on "
              f"{tl.get('n_days')} training days")
    b = models.backoffs
    print(f"  robust margins (test days {meta['splits']['tes']['test'][0]}..{meta['splits']['tes']['test'][1]}): "
          f"load factor {b.load_factor:.3f}, coil limit {b.limit_k:.2f} K, outlet {b.outlet_k:.2f} K")
    print(f"wrote {args.out}/ (meta.json lists every input, repair and fit figure); wall time "
          f"{time.perf_counter() - t:.1f} s\nplan from it: tescharge plan --models {args.out} --date YYYY-MM-DD "
          f"--forecast FILE.csv --out DIR")
    return 0


def cmd_schema(args) -> int:
    from .planning.bas_import import schema_text
    from .planning.forecast import FORECAST_FILE_COLUMNS

    print(schema_text())
    print("\nA day-ahead forecast file for `tescharge plan --forecast` (hourly or finer, regular):")
    for k, v in FORECAST_FILE_COLUMNS.items():
        print(f"  {k:<10} {v}")
    return 0


def cmd_emulate(args) -> int:
    from .emulator import EmulatorError, emulate_period
    from .emulator.report import format_season_figures, season_figures
    from .weather import WeatherError

    if args.end < args.start:
        raise CliError(f"--end {args.end.date()} is before --start {args.start.date()}")
    if args.spinup_days < 0:
        raise CliError(f"--spinup-days must be >= 0, got {args.spinup_days}")
    if args.out.suffix != ".parquet":
        raise CliError(f"--out must end in .parquet, got {args.out}")
    _writable_file(args.out)
    from dataclasses import replace

    from .emulator import BuildingConfig
    from .emulator.simulate import read_charge_table

    cfg = BuildingConfig()
    if args.no_optimal_start:
        cfg = replace(cfg, control=replace(cfg.control, optimal_start=False))
    t_wall = time.perf_counter()
    try:
        charge = args.charge_setpoint
        if isinstance(charge, Path):
            charge = read_charge_table(charge)
        result = emulate_period(args.weather, args.start, args.end, charge, seed=args.seed, config=cfg,
                                spinup_days=args.spinup_days, progress=not args.no_progress)
    except (WeatherError, EmulatorError, OSError) as exc:
        raise CliError(str(exc)) from exc
    result.to_parquet(args.out)
    wall = time.perf_counter() - t_wall
    figures = season_figures(result)
    print(format_season_figures(figures))
    print(f"\nwrote {args.out} ({len(result.bas)} rows x {result.bas.shape[1]} columns) and "
          f"{args.out.with_name(args.out.stem + '.daily.csv')}; wall time {wall:.1f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    stopped_by = []

    def on_sigterm(signum, frame):
        # `kill PID` stops the run as Ctrl-C does: raised as SIGINT, so that inside a CasADi solve the solver's
        # interrupt guard takes it (a KeyboardInterrupt raised here would end the solve as a failure, which the
        # fallback would answer and the store record as the day's plan)
        stopped_by.append(signum)
        if callable(signal.getsignal(signal.SIGINT)):
            signal.raise_signal(signal.SIGINT)
        raise KeyboardInterrupt

    def leave(code: int, text: str):
        sys.stderr.write(text)
        raise SystemExit(code)

    # the handler and the try come first: building the parser imports the emulator's configuration (scipy, about
    # a second), and an interrupt there was a bare KeyboardInterrupt traceback
    in_main_thread = threading.current_thread() is threading.main_thread()
    old_sigterm = signal.signal(signal.SIGTERM, on_sigterm) if in_main_thread else None
    args = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                            format="%(levelname)s %(name)s: %(message)s", force=True)
        return int(args.func(args) or 0)
    except TeschargeError as exc:  # an error the package means: one line
        leave(2, f"tescharge: error: {exc}\n")
    except KeyboardInterrupt:
        text = "interrupted before anything was written; run the command again"
        try:  # what is on disk, read back
            study = None if args is None else args.name if args.command == "study" else args.command
            out = getattr(args, "out", None) or Path("results") / str(study)
            if study == "season":
                from .studies.season import STRATEGIES, run_config, run_digest, season_days
                from .studies.store import complete_days

                weather = getattr(args, "weather", "seoul-tmyx")
                start, end = (getattr(args, k, None) for k in ("start", "end"))
                days = season_days(weather, quick=args.quick, start=None if start is None else str(start.date()),
                                   end=None if end is None else str(end.date()))
                cfg = run_config(quick=args.quick, overrides=getattr(args, "overrides", None))
                n = complete_days(out / "records" / run_digest(weather, cfg)[1], STRATEGIES, days)
                text = (f"interrupted: {n} of {len(days)} days are saved in {out}/; the same command resumes "
                        "from them")
            elif study == "closed_loop":
                from .studies.closed_loop_study import saved_text

                text = saved_text(out, quick=args.quick)
            elif study is not None and study not in ("plan", "emulate"):
                text = ("interrupted; the per-day records already written are kept, and the same command resumes "
                        "from them")
        except (Exception, KeyboardInterrupt):  # noqa: BLE001 - a second Ctrl-C or an unreadable folder: the short line
            if args is not None and args.command in ("season", "study"):
                text = "interrupted; the records already written are kept, and the same command resumes from them"
        leave(128 + int(stopped_by[0] if stopped_by else signal.SIGINT), f"tescharge: {text}\n")
    except Exception as exc:  # noqa: BLE001 - anything else is a bug: say so, without a bare traceback
        if args is None or args.verbose:
            raise
        from . import __version__

        leave(3, f"tescharge: internal error: {type(exc).__name__}: {exc}\n"
                 f"  This is a bug in tescharge {__version__}; please report it with the command line "
                 f"(rerun with --verbose for the traceback).\n")
    finally:
        if old_sigterm is not None:
            signal.signal(signal.SIGTERM, old_sigterm)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
