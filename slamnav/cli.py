"""The command line (README.md "The command line"). The only module that prints to the user or exits.

Heavy packages (gtsam, open3d, rerun, the estimators) are imported inside the commands, so
``slamnav --help`` is fast. A :class:`~slamnav.errors.SlamnavError` or an ``OSError`` becomes one
line on stderr and exit status 2; Ctrl-C exits 130 and SIGTERM 143 without a traceback (both
unwind, so a run's temporary files are removed).
"""

from __future__ import annotations

import contextlib
import functools
import logging
import sys
from pathlib import Path
from typing import List, Optional

import typer

from .errors import SlamnavError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="slamnav: INS/GNSS navigation and mapping (EKF + GTSAM factor graphs).")

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143

_state = {"quiet": False, "verbose": False}


def _progress():
    from .progress import TqdmProgress
    return TqdmProgress(disable=_state["quiet"])


def _fail(msg: str, code: int = EXIT_USER_ERROR) -> None:
    typer.echo(f"slamnav: error: {msg}", err=True)
    raise typer.Exit(code)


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


@app.callback()
def _main(quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bars."),
          verbose: bool = typer.Option(False, "--verbose", "-v", help="Log INFO messages.")):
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
    typer.echo(dumps_config(default_config()), nl=False)


@app.command()
@_user_errors
def simulate(scenario: str = typer.Argument(..., help="Scenario TOML file, or a name in datasets/ (e.g. paper_uav)."),
             out: Path = typer.Option(..., "--out", help="Output folder."),
             seed: int = typer.Option(0, "--seed", help="Seed of the one random generator."),
             duration: Optional[float] = typer.Option(None, "--duration", help="Cut the flight to S seconds.")):
    """Simulate a flight: flight.h5, truth.csv, landmarks_truth.csv, imu_errors_truth.json."""
    from . import sim as simmod
    sc = simmod.load_scenario(simmod.scenario_path(scenario))
    log = simmod.simulate(sc, seed=seed, duration_s=duration, progress=_progress())
    paths = simmod.write_simulation(log, out)
    for p in paths.values():
        typer.echo(str(p))


@app.command()
@_user_errors
def run(log: Path = typer.Argument(..., help="Native log (.h5 or a simulate folder) or dataset manifest (.toml)."),
        estimator: str = typer.Option(..., "--estimator", "-e", help="ekf | ekf-rts | batch | isam2 | fixed-lag"),
        out: Path = typer.Option(..., "--out", help="Output folder."),
        config: Optional[Path] = typer.Option(None, "--config", help="Configuration TOML (see dump-config)."),
        rerun: Optional[Path] = typer.Option(None, "--rerun", help="Also write a rerun recording (.rrd)."),
        ignore_sensor: List[str] = typer.Option([], "--ignore-sensor", help="Hide a stream from the estimator (repeatable): baro, mag, airspeed, gnss-velocity.")):
    """Run one estimator on a log and write trajectory.csv, run.json, metrics.json, map.*."""
    from .estimator import REGISTRY
    from .errors import UnknownEstimatorError
    if estimator not in REGISTRY:
        raise UnknownEstimatorError(f"unknown estimator {estimator!r}; choose one of: {', '.join(REGISTRY)}")
    cfg = _config(config)
    from .pipeline import run_path_to_dir
    s = run_path_to_dir(log, estimator, out, cfg, progress=_progress(), rerun_path=rerun,
                        ignore_sensors=ignore_sensor)
    typer.echo(f"{estimator}: {s.wall_s:.2f} s; outputs in {s.out_dir}")
    if s.warnings:
        typer.echo(f"slamnav: {len(s.warnings)} warning(s), listed in {s.out_dir / 'run.json'}:",
                   err=True)
        for w in s.warnings:
            typer.echo(f"  warning: {w}", err=True)
    if s.metrics:
        keys = ("pos_h_rmse_m", "pos_v_rmse_m", "vel_rmse_mps", "att_rmse_deg", "nees_mean", "map_rmse_m")
        typer.echo("  " + "  ".join(f"{k}={s.metrics[k]:.4g}" for k in keys
                                    if isinstance(s.metrics.get(k), (int, float))))
        if s.metrics.get("truth_lacks"):
            typer.echo(f"  the truth lacks {s.metrics['truth_lacks']}: not scored")


@app.command("eval")
@_user_errors
def eval_(dirs: List[Path] = typer.Argument(..., help="Finished run folders."),
          out: Optional[Path] = typer.Option(None, "--out", help="Where to write plots (default: the first run folder's parent /eval).")):
    """Compare finished runs against truth: a table and PNG plots."""
    from .eval.compare import evaluate_run_dirs
    rep = evaluate_run_dirs(list(dirs), out, _progress())
    typer.echo(rep.table_text)
    for p in rep.plots:
        typer.echo(str(p))


@app.command("import")
@_user_errors
def import_(manifest: Path = typer.Argument(..., help="Dataset manifest (.toml)."),
            out: Path = typer.Option(..., "--out", help="Native log file to write (.h5).")):
    """Convert a real log (via its manifest) to the native format."""
    from .io.manifest import load_manifest
    from .io.native import write_flightlog
    log = load_manifest(manifest)
    p = write_flightlog(log, out)
    typer.echo(f"{p}: {len(log.imu)} IMU samples, {0 if log.gnss is None else len(log.gnss)} GNSS fixes, "
               f"{log.duration_s:.1f} s")


@app.command()
@_user_errors
def view(path: Path = typer.Argument(..., help="Rerun recording (.rrd).")):
    """Open a recording in the rerun viewer (or explain how on a headless machine)."""
    if not path.is_file():
        raise SlamnavError(f"{path}: file not found")
    from .viz.viewer import open_viewer
    typer.echo(open_viewer(path))


@app.command()
@_user_errors
def demo(out: Path = typer.Option(Path("demo_out"), "--out", help="Output folder."),
         quick: bool = typer.Option(False, "--quick", help="A shorter flight (for smoke tests).")):
    """Simulate the default flight, run every estimator, evaluate, write report + demo.rrd."""
    from .demo import run_demo
    s = run_demo(out, _progress(), quick=quick)
    typer.echo(s.table_text)
    m = s.mapping
    if m is not None and "batch" in m.run_dirs:
        mb, mn = m.metrics.get("batch", {}), m.metrics.get("batch_no_landmarks", {})
        typer.echo(f"mapping:   {mb.get('map_matched')} landmarks, map RMSE "
                   f"{mb.get('map_rmse_m', float('nan')):.2f} m; yaw RMSE "
                   f"{mb.get('yaw_rmse_deg', float('nan')):.3f} deg with landmarks, "
                   f"{mn.get('yaw_rmse_deg', float('nan')):.3f} deg without "
                   f"({m.run_dirs['batch'] / 'map.ply'})")
    typer.echo(f"report:    {s.report_path}")
    typer.echo(f"recording: {s.recording_path}  (open with: slamnav view {s.recording_path})")


@app.command()
@_user_errors
def warmup():
    """Compile the numba kernels into numba's cache now (once per install), not in a first run."""
    from .warmup import warm_kernel_cache
    r = warm_kernel_cache(_progress())
    typer.echo(f"numba kernels ready in {r.seconds:.1f} s ({', '.join(r.entry_kernels)}); "
               f"cache: {', '.join(r.cache_dirs)}")


EXPORT_FORMATS = ("tum", "rtklib-pos", "geojson", "kml")


@app.command()
@_user_errors
def export(run_dir: Path = typer.Argument(..., help="A finished run folder (trajectory.csv, run.json)."),
           fmt: str = typer.Option(..., "--format", "-f", help="tum | rtklib-pos | geojson | kml"),
           out: Path = typer.Option(..., "--out", help="File to write.")):
    """Export a run's trajectory (and map) to TUM, RTKLIB .pos, GeoJSON or KML."""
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
    typer.echo(str(p))


@app.command()
@_user_errors
def batch(logs: List[Path] = typer.Argument(..., help="Logs or manifests."),
          estimator: str = typer.Option(..., "--estimator", "-e"),
          out: Path = typer.Option(..., "--out"),
          scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address, e.g. tcp://host:8786."),
          workers: Optional[int] = typer.Option(None, "--workers", help="Local workers (default: cores)."),
          config: Optional[Path] = typer.Option(None, "--config")):
    """Run one estimator over many flights on Dask; DIR/summary.csv."""
    from .fleet.batch import run_batch
    rep = run_batch(list(logs), estimator, out, _config(config), scheduler=scheduler,
                    workers=workers, progress=_progress())
    typer.echo(rep.table_text)
    if rep.interrupted:
        _fail("interrupted: finished flights are kept, the rest are marked 'not run' in summary.csv",
              EXIT_INTERRUPTED)
    if rep.n_failed:
        raise typer.Exit(1)


@app.command()
@_user_errors
def montecarlo(scenario: str = typer.Argument(...),
               runs: int = typer.Option(..., "--runs"),
               estimator: List[str] = typer.Option(..., "--estimator", "-e"),
               out: Path = typer.Option(..., "--out"),
               scheduler: Optional[str] = typer.Option(None, "--scheduler"),
               workers: Optional[int] = typer.Option(None, "--workers"),
               duration: Optional[float] = typer.Option(None, "--duration"),
               seed0: int = typer.Option(0, "--seed0", help="Seed of the first run (runs use seed0, seed0+1, ...)."),
               config: Optional[Path] = typer.Option(None, "--config")):
    """Monte-Carlo: N seeds of a scenario, estimators on each, NEES/NIS against chi-square bounds."""
    from .fleet.montecarlo import run_montecarlo
    rep = run_montecarlo(scenario, runs, list(estimator), out, _config(config), scheduler=scheduler,
                         workers=workers, seed0=seed0, duration_s=duration, progress=_progress())
    typer.echo(rep.table_text)
    if rep.interrupted:
        _fail("interrupted: finished runs are kept", EXIT_INTERRUPTED)


@app.command()
@_user_errors
def replay(log: Path = typer.Argument(..., help="Native log (.h5 or a simulate folder) or dataset manifest (.toml)."),
           to: str = typer.Option(..., "--to", help="Where to send: udp://HOST:PORT, tcp://HOST:PORT, serial:DEV[:BAUD]."),
           speed: float = typer.Option(1.0, "--speed", help="Times real time."),
           drop: float = typer.Option(0.0, "--drop", help="Probability that a packet is not sent."),
           reorder: float = typer.Option(0.0, "--reorder", help="Probability that a packet is swapped with the next."),
           seed: int = typer.Option(0, "--seed", help="Seed of the loss/reorder generator."),
           gnss_message: str = typer.Option("GPS_INPUT", "--gnss-message", help="GPS_INPUT | GPS_RAW_INT")):
    """Send a log as MAVLink (HIGHRES_IMU + GPS_INPUT), paced on its own clock (docs/live.md)."""
    from .live.replay import ReplayOptions, replay as replay_log
    from .pipeline import load_log, resolve_log_path
    opts = ReplayOptions(speed, drop, reorder, seed, gnss_message)
    s = replay_log(load_log(resolve_log_path(log)), to, opts)
    typer.echo(f"replay: {s.sent} packets sent, {s.dropped} dropped, {s.reordered} reordered, "
               f"t {s.t_span_s[0]:.3f}..{s.t_span_s[1]:.3f} s in {s.wall_s:.2f} s wall")


@app.command()
@_user_errors
def live(manifest: Path = typer.Argument(..., help="Live manifest (.toml) with a [source] table."),
         estimator: str = typer.Option("ekf", "--estimator", "-e", help="ekf | isam2 | fixed-lag"),
         out: Path = typer.Option(..., "--out", help="Output folder (live.csv while running)."),
         config: Optional[Path] = typer.Option(None, "--config", help="Configuration TOML (see dump-config)."),
         rerun: Optional[Path] = typer.Option(None, "--rerun", help="Also write a rerun recording (.rrd)."),
         rerun_serve: bool = typer.Option(False, "--rerun-serve", help="Serve the live recording to a rerun viewer."),
         publish: Optional[str] = typer.Option(None, "--publish", help="Send the estimate as MAVLink to udp://HOST:PORT.")):
    """Run an estimator on a live stream until its end, Ctrl-C or SIGTERM (docs/live.md)."""
    from .live.manifest import load_live_manifest
    from .live.runner import LiveOptions, run_live
    if rerun is not None and rerun_serve:
        raise SlamnavError("give --rerun FILE.rrd or --rerun-serve, not both")
    s = run_live(load_live_manifest(manifest), _config(config), out,
                 LiveOptions(estimator, publish, rerun, rerun_serve,
                             announce=lambda m: typer.echo(m, err=True)))
    lat = s.record.get("update_latency") or {}
    typer.echo(f"live {estimator}: stopped by {s.stopped_by}; {s.rows} rows; update latency p95 "
               f"{lat.get('p95_s', float('nan')) * 1e3:.1f} ms; outputs in {s.out_dir}")


def main() -> None:
    """The ``slamnav`` entry point. It ends the process with ``os._exit`` once the other threads
    have finished, the atexit handlers have run and stdio is flushed: the interpreter's own
    teardown after a numba/LLVM run costs 1-3 s per process (measured in docs/performance.md) and
    does nothing for the outputs, which are written atomically and closed by then."""
    import signal
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        app()
        code = 0
    except Terminated:
        typer.echo("slamnav: terminated", err=True)
        code = EXIT_TERMINATED
    except KeyboardInterrupt:
        typer.echo("slamnav: interrupted", err=True)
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
