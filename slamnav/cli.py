"""The command line (README.md "The command line"). The only module that prints to the user or exits.

Heavy packages (gtsam, open3d, rerun, the estimators) are imported inside the commands, so
``slamnav --help`` is fast. The parser is click itself (typer's foundation): typer 0.29 builds
its option coercion on pydantic, 0.2-0.3 s of CPU and ~6 MB per process before a command starts
(docs/performance.md). A :class:`~slamnav.errors.SlamnavError` or an ``OSError`` becomes one
line on stderr and exit status 2; Ctrl-C exits 130 and SIGTERM 143 without a traceback (both
unwind, so a run's temporary files are removed).
"""

from __future__ import annotations

import contextlib
import functools
import logging
import sys
from pathlib import Path
from typing import Optional

import click

from .errors import SlamnavError

#: a path argument or option, given to the command as a :class:`~pathlib.Path`
PATH = click.Path(path_type=Path)

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143

_state = {"quiet": False, "verbose": False}


def _progress():
    from .progress import TqdmProgress
    return TqdmProgress(disable=_state["quiet"])


def _fail(msg: str, code: int = EXIT_USER_ERROR) -> None:
    click.echo(f"slamnav: error: {msg}", err=True)
    raise click.exceptions.Exit(code)


def _user_errors(fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SlamnavError as e:
            _fail(str(e).splitlines()[0] if str(e) else type(e).__name__)
        except OSError as e:  # the environment (disk full, permissions), not a bug of slamnav
            where = f"{e.filename}: " if e.filename else ""
            from .io.run_dir import os_reason
            _fail(f"{where}{os_reason(e)}")
        except KeyboardInterrupt as e:
            _fail_interrupted(e)
        except Exception as e:
            ki = _interrupt_in_chain(e)
            if ki is None:
                raise
            _fail_interrupted(ki)  # e.g. a C extension's import turned the signal into ImportError
    return wrapper


def _fail_interrupted(e: KeyboardInterrupt) -> None:
    if isinstance(e, Terminated):
        _fail("terminated", EXIT_TERMINATED)
    _fail("interrupted", EXIT_INTERRUPTED)


def _interrupt_in_chain(e: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt (or Terminated) that caused ``e``, if any."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that a run cleans up as on Ctrl-C."""


def _raise_terminated(signum, frame):
    raise Terminated()


@click.group(no_args_is_help=True, context_settings={"help_option_names": ["--help"]})
@click.option("--quiet", "-q", is_flag=True, help="No progress bars.")
@click.option("--verbose", "-v", is_flag=True, help="Log INFO messages.")
def app(quiet: bool, verbose: bool):
    """slamnav: INS/GNSS navigation and mapping (EKF + GTSAM factor graphs)."""
    _state["quiet"] = quiet
    _state["verbose"] = verbose
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)


def _config(path: Optional[Path]):
    from .config import load_config
    return load_config(path)


@app.command("dump-config")
@_user_errors
def dump_config():
    """Print the full default configuration (TOML); --config accepts it back."""
    from .config import default_config, dumps_config
    click.echo(dumps_config(default_config()), nl=False)


@app.command("simulate")
@click.argument("scenario")
@click.option("--out", type=PATH, required=True, help="Output folder.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the one random generator.")
@click.option("--duration", type=float, default=None, help="Cut the flight to S seconds.")
@_user_errors
def simulate(scenario: str, out: Path, seed: int, duration: Optional[float]):
    """Simulate a flight: flight.h5, truth.csv, landmarks_truth.csv, imu_errors_truth.json.

    SCENARIO: a scenario TOML file, or a name in datasets/ (e.g. paper_uav)."""
    from . import sim as simmod
    sc = simmod.load_scenario(simmod.scenario_path(scenario))
    log = simmod.simulate(sc, seed=seed, duration_s=duration, progress=_progress())
    paths = simmod.write_simulation(log, out)
    for p in paths.values():
        click.echo(str(p))


@app.command("run")
@click.argument("log", type=PATH)
@click.option("--estimator", "-e", required=True, help="ekf | ekf-rts | batch | isam2 | fixed-lag")
@click.option("--out", type=PATH, required=True, help="Output folder.")
@click.option("--config", type=PATH, default=None, help="Configuration TOML (see dump-config).")
@click.option("--rerun", type=PATH, default=None, help="Also write a rerun recording (.rrd).")
@click.option("--ignore-sensor", multiple=True, help="Hide a stream from the estimator (repeatable): baro, mag, airspeed, gnss-velocity.")
@_user_errors
def run(log: Path, estimator: str, out: Path, config: Optional[Path], rerun: Optional[Path],
        ignore_sensor: tuple[str, ...]):
    """Run one estimator on a log and write trajectory.csv, run.json, metrics.json, map.*.

    LOG: a native log (.h5 or a simulate folder) or a dataset manifest (.toml)."""
    from .estimator import REGISTRY
    from .errors import UnknownEstimatorError
    if estimator not in REGISTRY:
        raise UnknownEstimatorError(f"unknown estimator {estimator!r}; choose one of: {', '.join(REGISTRY)}")
    cfg = _config(config)
    from .pipeline import run_path_to_dir
    s = run_path_to_dir(log, estimator, out, cfg, progress=_progress(), rerun_path=rerun,
                        ignore_sensors=list(ignore_sensor))
    click.echo(f"{estimator}: {s.wall_s:.2f} s; outputs in {s.out_dir}")
    if s.warnings:
        click.echo(f"slamnav: {len(s.warnings)} warning(s), listed in {s.out_dir / 'run.json'}:",
                   err=True)
        for w in s.warnings:
            click.echo(f"  warning: {w}", err=True)
    if s.metrics:
        keys = ("pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "att_rmse_deg", "nees_mean", "map_rmse_m")
        click.echo("  " + "  ".join(f"{k}={s.metrics[k]:.4g}" for k in keys
                                    if isinstance(s.metrics.get(k), (int, float))))
        if s.metrics.get("truth_lacks"):
            click.echo(f"  the truth lacks {s.metrics['truth_lacks']}: not scored")


@app.command("eval")
@click.argument("dirs", type=PATH, nargs=-1, required=True)
@click.option("--out", type=PATH, default=None, help="Where to write plots (default: the first run folder's parent /eval).")
@_user_errors
def eval_(dirs: tuple[Path, ...], out: Optional[Path]):
    """Compare finished runs against truth: a table and PNG plots.

    DIRS: finished run folders."""
    from .eval.compare import evaluate_run_dirs
    rep = evaluate_run_dirs(list(dirs), out, _progress())
    click.echo(rep.table_text)
    for p in rep.plots:
        click.echo(str(p))


@app.command("import")
@click.argument("manifest", type=PATH)
@click.option("--out", type=PATH, required=True, help="Native log file to write (.h5).")
@_user_errors
def import_(manifest: Path, out: Path):
    """Convert a real log (via its manifest, a .toml) to the native format."""
    from .io.manifest import load_manifest
    from .io.native import write_flightlog
    log = load_manifest(manifest)
    p = write_flightlog(log, out)
    click.echo(f"{p}: {len(log.imu)} IMU samples, {0 if log.gnss is None else len(log.gnss)} GNSS fixes, "
               f"{log.duration_s:.1f} s")


@app.command("view")
@click.argument("path", type=PATH)
@_user_errors
def view(path: Path):
    """Open a recording (.rrd) in the rerun viewer (or explain how on a headless machine)."""
    if not path.is_file():
        raise SlamnavError(f"{path}: file not found")
    from .viz.viewer import open_viewer
    click.echo(open_viewer(path))


@app.command("demo")
@click.option("--out", type=PATH, default=Path("demo_out"), show_default=True, help="Output folder.")
@click.option("--quick", is_flag=True, help="A shorter flight (for smoke tests).")
@_user_errors
def demo(out: Path, quick: bool):
    """Simulate the default flight, run every estimator, evaluate, write report + demo.rrd."""
    from .demo import run_demo
    s = run_demo(out, _progress(), quick=quick)
    click.echo(s.table_text)
    m = s.mapping
    if m is not None and "batch" in m.run_dirs:
        mb, mn = m.metrics.get("batch", {}), m.metrics.get("batch_no_landmarks", {})
        click.echo(f"mapping:   {mb.get('map_matched')} landmarks, map RMSE "
                   f"{mb.get('map_rmse_m', float('nan')):.2f} m; yaw RMSE "
                   f"{mb.get('yaw_rmse_deg', float('nan')):.3f} deg with landmarks, "
                   f"{mn.get('yaw_rmse_deg', float('nan')):.3f} deg without "
                   f"({m.run_dirs['batch'] / 'map.ply'})")
    click.echo(f"report:    {s.report_path}")
    click.echo(f"recording: {s.recording_path}  (open with: slamnav view {s.recording_path})")


@app.command("warmup")
@_user_errors
def warmup():
    """Compile the numba kernels into numba's cache now (once per install), not in a first run."""
    from .warmup import warm_kernel_cache
    r = warm_kernel_cache(_progress())
    click.echo(f"numba kernels ready in {r.seconds:.1f} s ({', '.join(r.entry_kernels)}); "
               f"cache: {', '.join(r.cache_dirs)}")


EXPORT_FORMATS = ("tum", "rtklib-pos", "geojson", "kml")


@app.command("export")
@click.argument("run_dir", type=PATH)
@click.option("--format", "-f", "fmt", required=True, help="tum | rtklib-pos | geojson | kml")
@click.option("--out", type=PATH, required=True, help="File to write.")
@_user_errors
def export(run_dir: Path, fmt: str, out: Path):
    """Export a run's trajectory (and map) to TUM, RTKLIB .pos, GeoJSON or KML.

    RUN_DIR: a finished run folder (trajectory.csv, run.json)."""
    from .io import exporters
    from .io.run_files import RunDir
    from .io.trajectory_csv import read_trajectory_csv
    if fmt not in EXPORT_FORMATS:
        raise SlamnavError(f"unknown export format {fmt!r}; choose one of: {', '.join(EXPORT_FORMATS)}")
    time_ref = RunDir(run_dir).time_ref_s()
    tr = read_trajectory_csv(run_dir / "trajectory.csv", time_ref_s=time_ref)
    lmap = None
    if (run_dir / "map.csv").is_file():
        from .mapping.export import read_map_csv
        lmap = read_map_csv(run_dir / "map.csv")
    if fmt == "tum":
        p = exporters.write_tum(tr, out, tr.lla[0], time_ref)
    elif fmt == "rtklib-pos":
        p = exporters.write_rtklib_pos(tr, out, time_ref)
    elif fmt == "geojson":
        p = exporters.write_geojson(tr, lmap, out)
    else:
        p = exporters.write_kml(tr, lmap, out)
    click.echo(str(p))


def _fleet_options(fn):
    """The Dask options of ``batch`` and ``montecarlo``."""
    fn = click.option("--config", type=PATH, default=None)(fn)
    fn = click.option("--workers", type=int, default=None, help="Local workers (default: cores).")(fn)
    return click.option("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786.")(fn)


@app.command("batch")
@click.argument("logs", type=PATH, nargs=-1, required=True)
@click.option("--estimator", "-e", required=True)
@click.option("--out", type=PATH, required=True)
@_fleet_options
@_user_errors
def batch(logs: tuple[Path, ...], estimator: str, out: Path, scheduler: Optional[str],
          workers: Optional[int], config: Optional[Path]):
    """Run one estimator over many flights on Dask; DIR/summary.csv.

    LOGS: logs or manifests."""
    from .fleet.batch import run_batch
    rep = run_batch(list(logs), estimator, out, _config(config), scheduler=scheduler,
                    workers=workers, progress=_progress())
    click.echo(rep.table_text)
    if rep.interrupted:
        _fail("interrupted: finished flights are kept, the rest are marked 'not run' in summary.csv",
              EXIT_INTERRUPTED)
    if rep.n_failed:
        raise click.exceptions.Exit(1)


@app.command("montecarlo")
@click.argument("scenario")
@click.option("--runs", type=int, required=True)
@click.option("--estimator", "-e", multiple=True, required=True)
@click.option("--out", type=PATH, required=True)
@click.option("--duration", type=float, default=None)
@click.option("--seed0", type=int, default=0, show_default=True, help="Seed of the first run (runs use seed0, seed0+1, ...).")
@_fleet_options
@_user_errors
def montecarlo(scenario: str, runs: int, estimator: tuple[str, ...], out: Path, duration: Optional[float],
               seed0: int, scheduler: Optional[str], workers: Optional[int], config: Optional[Path]):
    """Monte-Carlo: N seeds of a scenario, estimators on each, NEES/NIS against chi-square bounds."""
    from .fleet.montecarlo import run_montecarlo
    rep = run_montecarlo(scenario, runs, list(estimator), out, _config(config), scheduler=scheduler,
                         workers=workers, seed0=seed0, duration_s=duration, progress=_progress())
    click.echo(rep.table_text)
    if rep.interrupted:
        _fail("interrupted: finished runs are kept", EXIT_INTERRUPTED)


@app.command("replay")
@click.argument("log", type=PATH)
@click.option("--to", required=True, help="Where to send: udp://HOST:PORT, tcp://HOST:PORT, serial:DEV[:BAUD].")
@click.option("--speed", type=float, default=1.0, show_default=True, help="Times real time.")
@click.option("--drop", type=float, default=0.0, show_default=True, help="Probability that a packet is not sent.")
@click.option("--reorder", type=float, default=0.0, show_default=True, help="Probability that a packet is swapped with the next.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the loss/reorder generator.")
@click.option("--gnss-message", default="GPS_INPUT", show_default=True, help="GPS_INPUT | GPS_RAW_INT")
@_user_errors
def replay(log: Path, to: str, speed: float, drop: float, reorder: float, seed: int, gnss_message: str):
    """Send a log as MAVLink (HIGHRES_IMU + GPS_INPUT), paced on its own clock (docs/live.md).

    LOG: a native log (.h5 or a simulate folder) or a dataset manifest (.toml)."""
    from .live.replay import ReplayOptions, replay as replay_log
    from .pipeline import load_log, resolve_log_path
    opts = ReplayOptions(speed, drop, reorder, seed, gnss_message)
    s = replay_log(load_log(resolve_log_path(log)), to, opts)
    click.echo(f"replay: {s.sent} packets sent, {s.dropped} dropped, {s.reordered} reordered, "
               f"t {s.t_span_s[0]:.3f}..{s.t_span_s[1]:.3f} s in {s.wall_s:.2f} s wall")


@app.command("live")
@click.argument("manifest", type=PATH)
@click.option("--estimator", "-e", default="ekf", show_default=True, help="ekf | isam2 | fixed-lag")
@click.option("--out", type=PATH, required=True, help="Output folder (live.csv while running).")
@click.option("--config", type=PATH, default=None, help="Configuration TOML (see dump-config).")
@click.option("--rerun", type=PATH, default=None, help="Also write a rerun recording (.rrd).")
@click.option("--rerun-serve", is_flag=True, help="Serve the live recording to a rerun viewer.")
@click.option("--publish", default=None, help="Send the estimate as MAVLink to udp://HOST:PORT.")
@_user_errors
def live(manifest: Path, estimator: str, out: Path, config: Optional[Path], rerun: Optional[Path],
         rerun_serve: bool, publish: Optional[str]):
    """Run an estimator on a live stream until its end, Ctrl-C or SIGTERM (docs/live.md).

    MANIFEST: a live manifest (.toml) with a [source] table."""
    from .live.manifest import load_live_manifest
    from .live.runner import LiveOptions, run_live
    if rerun is not None and rerun_serve:
        raise SlamnavError("give --rerun FILE.rrd or --rerun-serve, not both")
    s = run_live(load_live_manifest(manifest), _config(config), out,
                 LiveOptions(estimator, publish, rerun, rerun_serve,
                             announce=lambda m: click.echo(m, err=True)))
    lat = s.record.get("update_latency") or {}
    click.echo(f"live {estimator}: stopped by {s.stopped_by}; {s.rows} rows; update latency p95 "
               f"{lat.get('p95_s', float('nan')) * 1e3:.1f} ms; outputs in {s.out_dir}")


def main() -> None:
    """The ``slamnav`` entry point. It ends the process with ``os._exit`` once the other threads
    have finished, the atexit handlers have run and stdio is flushed: the interpreter's own
    teardown after a numba/LLVM run costs 1-3 s per process (measured in docs/performance.md) and
    does nothing for the outputs, which are written atomically and closed by then."""
    import os
    import signal
    # pyarrow (the CSV reader and writer) allocates from the C library's malloc, not from its
    # mimalloc pool, which keeps freed segments mapped: -10 MB of peak RSS in an ekf run
    # (docs/performance.md). Read when pyarrow is imported, i.e. later, inside the command.
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        app()
        code = 0
    except Terminated:
        click.echo("slamnav: terminated", err=True)
        code = EXIT_TERMINATED
    except KeyboardInterrupt:
        click.echo("slamnav: interrupted", err=True)
        code = EXIT_INTERRUPTED
    except SystemExit as e:
        code = _exit_code(e.code)
    _exit_now(code)


def _exit_code(code) -> int:
    """``sys.exit`` semantics: None is 0, an int itself, anything else is printed and 1."""
    if code is None or isinstance(code, int):
        return code or 0
    print(code, file=sys.stderr)
    return 1


def _exit_now(code: int) -> None:
    import atexit
    import os
    import threading
    for t in threading.enumerate():  # what the interpreter would wait for before atexit
        if t is not threading.current_thread() and not t.daemon:
            t.join()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed or broken pipe: nothing to flush
            stream.flush()
    os._exit(code)


if __name__ == "__main__":
    main()
