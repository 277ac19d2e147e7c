"""Which parameter limits robust performance: the mixed-mu peak with one parameter held fixed.

For each uncertain parameter of a loop's M-Delta realization, the D-G upper bound of mu_RP
(:func:`~.mu_descent.mixed_mu_descent`) is recomputed at the peak frequencies with that
parameter's channels removed (the parameter held at the centre of its range; removing a block
of ``Delta`` is the principal submatrix of ``M`` without its rows and columns). The parameter
whose removal lowers the peak most is the one that limits robust performance: widening the
design's tolerance of it, or narrowing its range with a physical reason, is what moves the
bound. This is the report MATLAB's ``robgain``/``wcgain`` sensitivity gives, on the bound.

Pure numerics on arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mgrs_design.robust.mixed_mu import Structure
from mgrs_design.robust.mu_descent import mixed_mu_descent

__all__ = ["ParameterInfluence", "parameter_influence"]


@dataclass(frozen=True)
class ParameterInfluence:
    """The peak mu_RP bound with one parameter held at its centre.

    Attributes
    ----------
    parameter : str
    channels : int
        Its repetitions in the reduced M-Delta model.
    peak_mu_rp_without : float
        The largest D-G upper bound over the analysed frequencies without its channels.
    """

    parameter: str
    channels: int
    peak_mu_rp_without: float

    def as_dict(self) -> dict:
        return {"parameter": self.parameter, "channels": self.channels,
                "peak_mu_rp_without": float(self.peak_mu_rp_without)}


def parameter_influence(matrices, structure: Structure, index, names, *,
                        max_iter: int = 200) -> tuple:
    """The peak mu_RP without each parameter, most limiting first.

    Parameters
    ----------
    matrices : sequence of ndarray
        ``M(j w)`` at the frequencies to judge (the peak frequencies), rows and columns in the
        order of ``structure``: the real blocks (one per parameter, in ``index`` order), then
        the full complex performance block.
    structure : Structure
        The robust-performance structure of ``M``.
    index : array_like of int
        The parameter of each real channel (sorted, as the blocks are).
    names : sequence of str
        Parameter names (``names[index[k]]`` names channel ``k``).
    max_iter : int
        L-BFGS iterations of each stage of the bound.

    Returns
    -------
    tuple of ParameterInfluence
        Sorted by ``peak_mu_rp_without``, ascending (the most limiting parameter first).
    """
    index = np.asarray(index, dtype=int)
    params, counts = np.unique(index, return_counts=True)
    n = structure.n
    out = []
    for p, c in zip(params, counts):
        keep = np.concatenate([np.flatnonzero(index != p), np.arange(index.size, n)])
        kinds = tuple(k for k, q in zip(structure.kinds[:-1], params) if q != p)
        sizes = tuple(s for s, q in zip(structure.sizes[:-1], params) if q != p)
        sub = Structure(kinds + (structure.kinds[-1],), sizes + (structure.sizes[-1],))
        peak = max(mixed_mu_descent(M[np.ix_(keep, keep)], sub, max_iter=max_iter).upper
                   for M in matrices)
        out.append(ParameterInfluence(str(names[p]), int(c), float(peak)))
    return tuple(sorted(out, key=lambda x: (x.peak_mu_rp_without, x.parameter)))
