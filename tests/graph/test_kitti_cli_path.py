"""The KITTI figure of ``scripts/kitti_gtsam.py`` (in-process, slamnav/eval/kitti_example.py) and
the one of ``slamnav run`` on the files it writes (a subprocess, as a user runs it) are the same
figure: the same log, configuration and held-out scoring (docs/graph.md, KITTI)."""

import subprocess
import sys
from pathlib import Path

import pytest

from slamnav.eval import kitti_example as kg
from slamnav.graph.estimator import make_estimator
from slamnav.graph.kitti_reference import example_data_files
from slamnav.io.readers.kitti import read_kitti_gnss
from slamnav.progress import Progress

REPO = Path(__file__).resolve().parents[2]


def _cli_run(f: kg.ExampleFiles, cfg: Path, out: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "slamnav", "--quiet", "run", str(f.manifest),
                        "--estimator", "batch", "--config", str(cfg), "--out", str(out)],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr


def test_written_fixes_are_the_selection(tmp_path):
    """The given-fix file holds the example's rows (row 1 with 1 m, the rest the file's sigma),
    the held-out file every other row from row 1 on, both as read from the wheel's file."""
    f = kg.write_example_files(tmp_path, *example_data_files())
    full, given, held = (read_kitti_gnss(p) for p in (example_data_files()[1], f.gps_given, f.gps_held_out))
    used = kg.used_rows(len(full), 10, "example")
    assert (given.t0_s + given.t == pytest.approx(full.t0_s + full.t[used], abs=1e-9))
    assert given.lla == pytest.approx(full.lla[used], abs=1e-12)
    assert given.pos_sigma_n[0] == pytest.approx([1.0] * 3)
    assert given.pos_sigma_n[1:] == pytest.approx(full.pos_sigma_n[used][1:])
    assert list(f.rows_held) == [i for i in range(1, len(full)) if not used[i]]
    assert held.lla == pytest.approx(full.lla[f.rows_held], abs=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("car", [False, True], ids=["plain", "car"])
def test_cli_path_scores_the_scripts_figure(tmp_path, car):
    """batch: the held-out 3D RMS of ``slamnav run`` equals the script's (measured 2026-12-18:
    plain 0.766 m, car 0.658 m on both paths, equal to 1e-12 m)."""
    f = kg.write_example_files(tmp_path, *example_data_files())
    cfg = kg.write_example_config(tmp_path / "cfg.toml", car=car)
    _cli_run(f, cfg, tmp_path / "run")
    rms_cli, n_cli = kg.score_run(tmp_path / "run", f)
    case = kg.load_case(*example_data_files())
    tr = make_estimator("batch").run(case.log, kg.example_config(car=car), Progress()).trajectory
    rms_script, n_script = kg.held_out_rms(tr.t, tr.lla, case.t_held, case.lla_held)
    assert n_cli == n_script == 422
    assert rms_cli == pytest.approx(rms_script, abs=1e-6)
    assert 0.5 < rms_cli < 0.9
