"""Attribution of the aided outage drift of `reproduce_paper.py` section 3 (seeds 1-20): the
free-inertial drift over paper_uav's 60 s outage with the filter's instrument-error estimates at
200 s, started from the filter's state, from it with the true yaw, with the true attitude, and
with the true attitude and velocity. Prints per seed and the RMS over the seeds.

    .venv/bin/python scripts/outage_drift_attribution.py
"""
import sys, numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
import reproduce_paper as rp
from slamnav import frames
from slamnav.sim import load_scenario, scenario_path, simulate
from slamnav.config import SlamnavConfig
from slamnav.config.ekf import EkfConfig
from ekf_montecarlo import ekf_overrides
sc = load_scenario(scenario_path("paper_uav"))
cfg = SlamnavConfig(ekf=EkfConfig(**ekf_overrides(sc, "paper25", None, [])))
res = {k: [] for k in ("filter", "true_yaw", "true_att", "true_att_vel")}
for seed in range(1, 21):
    log = simulate(sc, seed=seed)
    t, fwd, layout, align = rp.run_filter(log, cfg)
    tr = log.truth
    k200 = int(np.searchsorted(t, rp.T_OUT0, side="right")) - 1
    k260 = int(np.searchsorted(t, rp.T_OUT1))
    ks = np.searchsorted(fwd.par_k, np.arange(t.size), side="right") - 1
    par = fwd.par_hist[ks[k200]]
    nav = fwd.nav[k200]
    q_f = nav[6:10]
    e_f = frames.quat_to_euler(q_f); e_t = frames.quat_to_euler(tr.q_nb[k200])
    q_yaw = frames.euler_to_quat(np.array([e_f[0], e_f[1], e_t[2]]))
    variants = {"filter": (nav[0:3], nav[3:6], q_f), "true_yaw": (nav[0:3], nav[3:6], q_yaw),
                "true_att": (nav[0:3], nav[3:6], tr.q_nb[k200]),
                "true_att_vel": (nav[0:3], tr.vel_n[k200], tr.q_nb[k200])}
    for k, (lla, v, q) in variants.items():
        p, vv, _ = rp.free_inertial(log, k200, k260, par, cfg.ekf.rate_integration, rp.NavState(lla, v, q))
        res[k].append(np.hypot(p[-1, 0], p[-1, 1]))
    print(seed, " ".join(f"{k}={res[k][-1]:.2f}" for k in res), "yaw err deg", np.degrees(frames.attitude_error_n(frames.quat_to_dcm(q_f[None]), tr.R_nb[k200:k200+1]))[0].round(3), flush=True)
for k in res:
    print(k, "RMS horiz drift", np.sqrt(np.mean(np.square(res[k]))).round(2))
