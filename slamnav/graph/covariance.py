"""Marginal covariances of selected variables from one Bayes tree, in one top-down pass.

``gtsam.Marginals`` answers one query at a time: every ``marginalCovariance`` marginalises its
clique's separator again, and every joint query of more than two variables eliminates the whole
graph again. On a landmark graph, whose separators hold hundreds of landmarks, that is minutes
to hours. Here the graph is eliminated once (COLAMD, as ``Marginals`` does) and the covariance
is recovered clique by clique from the root down (the recursion of Kaess & Dellaert 2009,
"Covariance recovery from a square root information matrix"): for a clique's conditional
``R x_F + T x_S = d`` (unit noise) and its separator's covariance ``Σ_SS`` (from the parent's
joint),

    Σ_FS = -R⁻¹ T Σ_SS,   Σ_FF = R⁻¹ (R⁻ᵀ - T Σ_SF).

Each clique's joint over frontals and separator is kept only until its children have taken
their separators. The cost is of the order of one elimination, and only the requested blocks
are returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import gtsam
import numpy as np
from threadpoolctl import threadpool_limits

from ..ins._blas import linalg_extension

#: LAPACK (``dtrtri``) without the import of the whole scipy.linalg package (0.3-0.7 s): the
#: compiled module ``scipy.linalg.lapack`` re-exports
_flapack = linalg_extension("_flapack")
if _flapack is None:  # an unusual scipy layout: the ordinary import
    from scipy.linalg import lapack as _flapack


@dataclass(frozen=True)
class _Clique:
    """One conditional ``R x_F + T x_S = d`` of the tree (views into gtsam's memory: valid while
    the tree lives)."""
    keys: tuple[int, ...]  # frontals then separator
    n_frontal_keys: int
    R: np.ndarray
    T: np.ndarray
    parent: int | None  # first frontal key of the parent clique

    @property
    def n_frontal_dim(self) -> int:
        return self.R.shape[1]

    @property
    def frontals(self) -> tuple[int, ...]:
        return self.keys[:self.n_frontal_keys]

    @property
    def separator(self) -> tuple[int, ...]:
        return self.keys[self.n_frontal_keys:]


def _key_dims(values: gtsam.Values) -> dict[int, int]:
    vv = values.zeroVectors()
    return {int(k): int(vv.at(k).size) for k in values.keys()}


def _n_frontal_keys(keys: Sequence[int], n_frontal_dim: int, dims: dict[int, int]) -> int:
    n, d = 0, 0
    while d < n_frontal_dim:
        d += dims[keys[n]]
        n += 1
    return n


def _cliques(tree: gtsam.GaussianBayesTree, dims: dict[int, int]) -> dict[int, _Clique]:
    """Every clique of the tree, by its first frontal key (the tree is reached key by key)."""
    out: dict[int, _Clique] = {}
    for key in dims:
        c = tree[key]
        cond = c.conditional()
        first = int(cond.firstFrontalKey())
        if first in out:
            continue
        parent = None if c.isRoot() else int(c.parent().conditional().firstFrontalKey())
        # R() and S() are views into the tree's memory (no copy: a copy of every clique would
        # double the peak memory of the pass); the caller keeps the tree alive while they are used
        R = cond.R()
        keys = tuple(int(k) for k in cond.keys())
        out[first] = _Clique(keys, _n_frontal_keys(keys, R.shape[1], dims), R, cond.S(), parent)
    return out


def _offsets(keys: Sequence[int], dims: dict[int, int]) -> dict[int, np.ndarray]:
    """The rows of each key in a matrix over ``keys`` (each key's tangent dimensions)."""
    out, o = {}, 0
    for k in keys:
        out[k] = np.arange(o, o + dims[k])
        o += dims[k]
    return out


def _positions(where: dict[int, np.ndarray], keys: Sequence[int]) -> np.ndarray:
    return np.concatenate([where[k] for k in keys])


def _upper_inverse(R: np.ndarray) -> np.ndarray:
    """R⁻¹ of an upper-triangular R (LAPACK trtri; a zero pivot is an unobservable variable)."""
    Rinv, info = _flapack.dtrtri(R, lower=0)
    if info != 0:
        raise RuntimeError(f"Indeterminant system: zero pivot {info} in a clique's R")
    return Rinv


def _gather(S: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return S.take(idx, axis=0).take(idx, axis=1)


@dataclass(frozen=True)
class _Joint:
    """A clique's joint covariance over its keys (frontals, separator) and where each key is."""
    S: np.ndarray
    where: dict[int, np.ndarray]


def _root_joint(c: _Clique, dims: dict[int, int]) -> _Joint:
    Rinv = _upper_inverse(c.R)
    return _Joint(Rinv @ Rinv.T, _offsets(c.keys, dims))


def _children_joints(par: _Joint, kids: Sequence[_Clique], dims: dict[int, int],
                     full: Sequence[bool]) -> list[_Joint]:
    """The joints of all children of one clique from the parent's joint ``par``, with one
    product ``W Σ_UU`` for all of them (``U``: the union of their separators; ``W = R⁻¹ T``
    placed at each separator's columns of ``U``). ``full[i]``: child i's whole joint; otherwise
    only its frontal block (a leaf's marginal)."""
    seps = [c.separator for c in kids]
    union = sorted({k for sep in seps for k in sep}, key=lambda k: par.where[k][0])
    where_u = _offsets(union, dims)
    S_uu = _gather(par.S, _positions(par.where, union))
    rows = np.cumsum([0] + [c.n_frontal_dim for c in kids])
    W_all = np.zeros((int(rows[-1]), S_uu.shape[0]))
    idxs, Rinvs = [], []
    for i, c in enumerate(kids):
        idx = _positions(where_u, seps[i])
        Rinv = _upper_inverse(c.R)
        W_all[rows[i]:rows[i + 1], idx] = Rinv @ c.T
        idxs.append(idx)
        Rinvs.append(Rinv)
    G_all = W_all @ S_uu
    out = []
    for i, c in enumerate(kids):
        G, W = G_all[rows[i]:rows[i + 1]], W_all[rows[i]:rows[i + 1]]
        S_ff = Rinvs[i] @ Rinvs[i].T + G @ W.T
        S_ff = 0.5 * (S_ff + S_ff.T)
        if full[i]:
            S_fs = -G[:, idxs[i]]
            S = np.block([[S_ff, S_fs], [S_fs.T, _gather(S_uu, idxs[i])]])
            out.append(_Joint(S, _offsets(c.keys, dims)))
        else:
            out.append(_Joint(S_ff, _offsets(c.frontals, dims)))
    return out


def _group_home(groups: Sequence[Sequence[int]], cliques: dict[int, _Clique],
                owner: dict[int, int]) -> list[int | None]:
    """For each group, a clique whose frontals + separator hold all its keys (None if none)."""
    homes: list[int | None] = []
    for g in groups:
        home = None
        for k in g:
            cand = owner[k]
            if set(g) <= set(cliques[cand].keys):
                home = cand
                break
        homes.append(home)
    return homes


def _eliminate(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, factorization: str):
    gfg = graph.linearize(values)
    ordering = gtsam.Ordering.ColamdGaussianFactorGraph(gfg)
    if factorization == "QR":
        return gfg.eliminateMultifrontal(ordering, gtsam.EliminateQR)
    return gfg.eliminateMultifrontal(ordering)


def selected_covariances(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values,
                         groups: Sequence[Sequence[int]], factorization: str = "CHOLESKY"
                         ) -> list[np.ndarray | None]:
    """Joint marginal covariance of each group of keys (rows/columns in the group's key order,
    each key's tangent dimensions), at the linearisation point ``values``. None for a group
    whose keys share no clique (:class:`SelectedMarginals` asks gtsam then). Raises gtsam's
    indeterminant-system error on an unobservable graph, like ``gtsam.Marginals``.

    The pass is thousands of small products: one BLAS thread (threadpoolctl) runs it ~5x
    faster than a pool of threads contending for them."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _selected_covariances(graph, values, groups, factorization)


def _selected_covariances(graph, values, groups, factorization):
    dims = _key_dims(values)
    tree = _eliminate(graph, values, factorization)  # alive until the end: the cliques view it
    cliques = _cliques(tree, dims)
    owner = {k: first for first, c in cliques.items() for k in c.frontals}
    wanted: dict[int, list[int]] = {}
    for i, h in enumerate(_group_home(groups, cliques, owner)):
        if h is not None:
            wanted.setdefault(h, []).append(i)
    children: dict[int | None, list[int]] = {}
    for first, c in cliques.items():
        children.setdefault(c.parent, []).append(first)
    out: list[np.ndarray | None] = [None] * len(groups)

    def take(first: int, joint: _Joint) -> None:
        for i in wanted.get(first, []):
            out[i] = _gather(joint.S, _positions(joint.where, groups[i]))

    def needs_joint(first: int) -> bool:  # its children or a group reach into its separator
        front = set(cliques[first].frontals)
        return bool(children.get(first)) or any(not set(groups[i]) <= front
                                                for i in wanted.get(first, []))

    stack = [(first, _root_joint(cliques[first], dims)) for first in children.get(None, [])]
    for first, joint in stack:
        take(first, joint)
    while stack:  # depth first: a joint lives until its children have taken their separators
        first, par = stack.pop()
        kids = children.get(first, [])
        full = [needs_joint(k) for k in kids]
        joints = _children_joints(par, [cliques[k] for k in kids], dims, full) if kids else []
        for k, joint, f in zip(kids, joints, full):
            take(k, joint)
            if f:
                stack.append((k, joint))
    del cliques, tree  # the views first, then the tree they point into
    return out


def gtsam_marginals(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, factorization: str):
    """gtsam's own per-query marginals: ``gtsam.Marginals`` (Cholesky), or the Bayes tree of an
    iSAM2 built with QR (same ``marginalCovariance``/``jointMarginalCovariance`` calls)."""
    if factorization != "QR":
        return gtsam.Marginals(graph, values)
    p = gtsam.ISAM2Params()
    p.setFactorization("QR")
    isam = gtsam.ISAM2(p)
    isam.update(graph, values)
    return isam


@dataclass(frozen=True)
class _Matrix:
    """What gtsam's joint queries return: ``.fullMatrix()``."""
    M: np.ndarray

    def fullMatrix(self) -> np.ndarray:  # noqa: N802 (gtsam's name)
        return self.M


class SelectedMarginals:
    """The covariance queries of ``gtsam.Marginals`` (``marginalCovariance(key)``,
    ``jointMarginalCovariance(KeyVector)``) answered from blocks computed in one pass
    (:func:`selected_covariances`) for the groups of keys given here, and only those: a query
    outside them is a ``KeyError`` (a programming error, not a data error)."""

    def __init__(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values,
                 groups: Sequence[Sequence[int]], factorization: str = "CHOLESKY"):
        groups = [tuple(int(k) for k in g) for g in groups]
        covs = selected_covariances(graph, values, groups, factorization)
        missing = [i for i, c in enumerate(covs) if c is None]
        if missing:  # keys of a group in no common clique (e.g. the last keyframe's effective
            # bias of the IMU calibration: in no ImuFactor, linked to its pose only through the
            # differenced bias step to the previous keyframe's bias and kappa):
            # gtsam's exact joint query, one elimination each -- rare, so affordable
            ref = gtsam_marginals(graph, values, factorization)
            for i in missing:
                covs[i] = ref.jointMarginalCovariance(gtsam.KeyVector(list(groups[i]))).fullMatrix()
        self._dims = _key_dims(values)
        self._blocks = dict(zip(groups, covs))
        self._home = {k: g for g in self._blocks for k in g}

    def jointMarginalCovariance(self, keys) -> _Matrix:  # noqa: N802 (gtsam's name)
        want = tuple(int(k) for k in keys)
        if want in self._blocks:
            return _Matrix(self._blocks[want])
        g = self._home.get(want[0]) if want else None
        if g is None or not set(want) <= set(g):
            raise KeyError(f"no joint covariance was computed for keys {want}")
        return _Matrix(_gather(self._blocks[g], _positions(_offsets(g, self._dims), want)))

    def marginalCovariance(self, key: int) -> np.ndarray:  # noqa: N802 (gtsam's name)
        return self.jointMarginalCovariance([key]).fullMatrix()
