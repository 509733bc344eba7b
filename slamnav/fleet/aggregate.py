"""Monte-Carlo averages of per-run consistency series against their χ² bounds.

For ``n`` independent runs of a consistent estimator, the average NEES over runs at an epoch,
``(1/n) Σ_r e_r^T P_r^-1 e_r``, is distributed as ``χ²(n·d)/n`` (``d`` = 9 for the navigation
state, 3 for a block); its two-sided ``probability`` interval is
``[χ²⁻¹((1-p)/2, n·d)/n, χ²⁻¹((1+p)/2, n·d)/n]`` (Bar-Shalom, Li, Kirubarajan 2001, §5.4). The
same holds for NIS with ``d`` the measurement dimension; where runs have different dimensions at
an epoch the sum has ``Σ_r d_r`` degrees of freedom.

Per-epoch error statistics over runs: the mean (bias), the standard deviation and the RMS of
each of the 9 error components, and the RMS of the estimator's own 1-sigma (what the filter
believes the RMS error is).

Runs are matched on their epoch times (rounded to 1 µs); epochs present in every run are kept.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import SlamnavError
from .runseries import RunSeries

log_ = logging.getLogger(__name__)

NAV_DOF = 9
BLOCK_DOF = 3
#: errors are printed/plotted in these units: m, m/s, deg
COMPONENTS = ("dp_n_m", "dp_e_m", "dp_d_m", "dv_n_mps", "dv_e_mps", "dv_d_mps",
              "dth_n_deg", "dth_e_deg", "dth_d_deg")


def mean_chi2_bounds(total_dof, n_runs, probability: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Interval of the average of ``n_runs`` χ² values whose dof sum to ``total_dof``."""
    from scipy.stats import chi2  # scipy.stats costs ~1 s to import: only when aggregating
    a = (1.0 - probability) / 2.0
    total_dof = np.asarray(total_dof, float)
    n = np.asarray(n_runs, float)
    return chi2.ppf(a, total_dof) / n, chi2.ppf(1.0 - a, total_dof) / n


def _keys(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t, float) * 1e6).astype(np.int64)


def _take(t: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Indices into ``t`` of the (present, unique) epochs ``keys``."""
    k = _keys(t)
    _, first = np.unique(k, return_index=True)
    uk = k[first]
    return first[np.searchsorted(uk, keys)]


@dataclass(frozen=True, eq=False)
class McConsistency:
    """Averages over ``n_runs`` runs of one estimator (arrays per common epoch)."""

    estimator: str
    n_runs: int
    probability: float
    settle_s: float  #: epochs before this time are excluded from the fractions and means
    t: np.ndarray
    anees: np.ndarray  #: (K,) average 9-dof NEES (NaN without covariance)
    anees_blocks: dict  #: "pos"/"vel"/"att" -> (K,) average 3-dof NEES
    nees_bounds: tuple[float, float]
    block_bounds: tuple[float, float]
    err_mean: np.ndarray  #: (K, 9)
    err_std: np.ndarray  #: (K, 9)
    err_rms: np.ndarray  #: (K, 9)
    sigma_rms: np.ndarray  #: (K, 9) RMS over runs of the estimator's 1-sigma
    nis_t: np.ndarray
    anis: np.ndarray
    nis_lo: np.ndarray
    nis_hi: np.ndarray
    nis_dof_mean: np.ndarray

    @property
    def has_nees(self) -> bool:
        return bool(np.isfinite(self.anees).any())

    def _after(self, t):
        return np.asarray(t) >= self.settle_s

    def nees_fraction_inside(self, block: str | None = None) -> float:
        """Fraction of epochs after ``settle_s`` whose average NEES is inside its interval."""
        a = self.anees if block is None else self.anees_blocks[block]
        lo, hi = self.nees_bounds if block is None else self.block_bounds
        m = self._after(self.t) & np.isfinite(a)
        return float(np.mean((a[m] >= lo) & (a[m] <= hi))) if m.any() else float("nan")

    def nees_mean(self, block: str | None = None) -> float:
        a = self.anees if block is None else self.anees_blocks[block]
        m = self._after(self.t) & np.isfinite(a)
        return float(np.mean(a[m])) if m.any() else float("nan")

    def nis_fraction_inside(self) -> float:
        m = self._after(self.nis_t)
        if not m.any():
            return float("nan")
        a = self.anis[m]
        return float(np.mean((a >= self.nis_lo[m]) & (a <= self.nis_hi[m])))

    def nis_mean_normalised(self) -> float:
        """Mean over epochs after ``settle_s`` of ANIS / dof (1 for a consistent filter)."""
        m = self._after(self.nis_t)
        return float(np.mean(self.anis[m] / self.nis_dof_mean[m])) if m.any() else float("nan")

    def summary(self) -> dict[str, float | int]:
        out: dict[str, float | int] = {"runs": self.n_runs, "settle_s": self.settle_s,
                                       "probability": self.probability, "epochs": int(self.t.size)}
        if self.has_nees:
            out.update(anees_mean=self.nees_mean(), anees_frac_inside=self.nees_fraction_inside(),
                       anees_lo=self.nees_bounds[0], anees_hi=self.nees_bounds[1])
            for b in self.anees_blocks:
                out[f"anees_{b}_mean"] = self.nees_mean(b)
                out[f"anees_{b}_frac_inside"] = self.nees_fraction_inside(b)
        if self.nis_t.size:
            out.update(anis_norm_mean=self.nis_mean_normalised(),
                       anis_frac_inside=self.nis_fraction_inside(), nis_epochs=int(self.nis_t.size))
        m = self._after(self.t)
        if m.any():
            hrms = np.sqrt(np.mean(self.err_rms[m, 0] ** 2 + self.err_rms[m, 1] ** 2))
            out.update(pos_h_rms_m=float(hrms),
                       pos_v_rms_m=float(np.sqrt(np.mean(self.err_rms[m, 2] ** 2))),
                       vel_rms_mps=float(np.sqrt(np.mean(np.sum(self.err_rms[m, 3:6] ** 2, 1)))),
                       att_rms_deg=float(np.degrees(np.sqrt(np.mean(
                           np.sum(self.err_rms[m, 6:9] ** 2, 1))))))
        return out


class McAccumulator:
    """Running sums over runs of one estimator, one :class:`RunSeries` at a time, so the
    client can fold each run in as its task finishes (overlapping the remaining tasks) and
    never holds all runs in memory. The state is per common epoch: the number of runs, the
    mean and sum of squared deviations of the errors (Welford's update, numerically stable),
    and sums of squared errors, squared sigmas, NEES and NIS. Epochs missing from a run are
    dropped from the sums (only epochs every run has are kept)."""

    _NEES = ("nees", "nees_pos", "nees_vel", "nees_att")

    def __init__(self, estimator: str) -> None:
        self.estimator = estimator
        self.n = 0
        self.t_max = -np.inf  #: latest epoch of any run (the default settling time uses it)
        self._max_epochs = 0
        self._keys = np.zeros(0, np.int64)
        self._s: dict[str, np.ndarray] = {}
        self._nis_runs = 0
        self._nkeys = np.zeros(0, np.int64)
        self._ns: dict[str, np.ndarray] = {}

    def add(self, r: RunSeries) -> None:
        rk = np.unique(_keys(r.t))
        self._max_epochs = max(self._max_epochs, rk.size)
        if r.t.size:
            self.t_max = max(self.t_max, float(np.max(r.t)))
        if self.n == 0:
            self._keys = rk
            z = np.zeros((rk.size, 9))
            self._s = {"mean": z, "m2": z.copy(), "sq": z.copy(), "sig2": z.copy(),
                       **{k: np.zeros(rk.size) for k in self._NEES}}
        else:
            keep = np.isin(self._keys, rk, assume_unique=True)
            if not keep.all():
                self._keys = self._keys[keep]
                self._s = {k: v[keep] for k, v in self._s.items()}
        i = _take(r.t, self._keys)
        self.n += 1
        s = self._s
        e = r.err[i]
        delta = e - s["mean"]
        s["mean"] = s["mean"] + delta / self.n
        s["m2"] = s["m2"] + delta * (e - s["mean"])
        s["sq"] = s["sq"] + e ** 2
        s["sig2"] = s["sig2"] + r.sigma[i] ** 2
        for k in self._NEES:
            s[k] = s[k] + getattr(r, k)[i]
        if r.nis_t.size:
            nk = np.unique(_keys(r.nis_t))
            if self._nis_runs == 0:
                self._nkeys = nk
                self._ns = {"nis": np.zeros(nk.size), "dof": np.zeros(nk.size)}
            else:
                keep = np.isin(self._nkeys, nk, assume_unique=True)
                self._nkeys = self._nkeys[keep]
                self._ns = {k: v[keep] for k, v in self._ns.items()}
            j = _take(r.nis_t, self._nkeys)
            self._nis_runs += 1
            self._ns["nis"] = self._ns["nis"] + r.nis[j]
            self._ns["dof"] = self._ns["dof"] + r.nis_dof[j]

    def result(self, *, probability: float = 0.95, settle_s: float = 0.0) -> McConsistency:
        """The averages (see :func:`aggregate`)."""
        n, estimator = self.n, self.estimator
        if n == 0:
            raise SlamnavError(f"{estimator}: no finished run to aggregate")
        if self._keys.size == 0:
            raise SlamnavError(f"{estimator}: the runs share no evaluation epoch")
        dropped = self._max_epochs - self._keys.size
        if dropped:
            log_.info("%s: %d epochs not common to all %d runs were left out", estimator,
                      dropped, n)
        s = self._s
        lo9, hi9 = mean_chi2_bounds(NAV_DOF * n, n, probability)
        lo3, hi3 = mean_chi2_bounds(BLOCK_DOF * n, n, probability)
        if self._nis_runs == n:
            nis_t, anis = self._nkeys / 1e6, self._ns["nis"] / n
            nlo, nhi = mean_chi2_bounds(self._ns["dof"], n, probability)
            dof_mean = self._ns["dof"] / n
        else:
            if self._nis_runs:
                log_.info("%s: only %d of %d runs report NIS; NIS left out", estimator,
                          self._nis_runs, n)
            nis_t = anis = nlo = nhi = dof_mean = np.zeros(0)
        return McConsistency(
            estimator=estimator, n_runs=n, probability=probability, settle_s=float(settle_s),
            t=self._keys / 1e6, anees=s["nees"] / n,
            anees_blocks={b: s[f"nees_{b}"] / n for b in ("pos", "vel", "att")},
            nees_bounds=(float(lo9), float(hi9)), block_bounds=(float(lo3), float(hi3)),
            err_mean=s["mean"].copy(),
            err_std=np.sqrt(s["m2"] / (n - 1)) if n > 1 else np.zeros_like(s["mean"]),
            err_rms=np.sqrt(s["sq"] / n), sigma_rms=np.sqrt(s["sig2"] / n), nis_t=nis_t,
            anis=anis, nis_lo=np.asarray(nlo, float), nis_hi=np.asarray(nhi, float),
            nis_dof_mean=dof_mean)


def aggregate(estimator: str, runs: list[RunSeries], *, probability: float = 0.95,
              settle_s: float = 0.0) -> McConsistency:
    """Average ``runs`` (one estimator, several seeds) at their common epochs."""
    acc = McAccumulator(estimator)
    for r in runs:
        acc.add(r)
    return acc.result(probability=probability, settle_s=settle_s)


def epoch_table(mc: McConsistency) -> tuple[list[str], np.ndarray]:
    """Columns and rows of the per-epoch CSV (errors in m, m/s, deg)."""
    scale = np.array([1, 1, 1, 1, 1, 1] + [np.degrees(1.0)] * 3)
    cols = ["t", "anees", "anees_lo", "anees_hi", "anees_pos", "anees_vel", "anees_att"]
    data = [mc.t, mc.anees, np.full(mc.t.size, mc.nees_bounds[0]),
            np.full(mc.t.size, mc.nees_bounds[1]), mc.anees_blocks["pos"],
            mc.anees_blocks["vel"], mc.anees_blocks["att"]]
    for stat, arr in (("mean", mc.err_mean), ("std", mc.err_std), ("rms", mc.err_rms),
                      ("sigma_rms", mc.sigma_rms)):
        for j, c in enumerate(COMPONENTS):
            cols.append(f"{stat}_{c}")
            data.append(arr[:, j] * scale[j])
    return cols, np.column_stack(data)
