"""Sampling and planning: the per-run dispersion values, the per-run scenarios and the campaign fingerprint.

Seeds (docs/architecture.md, "Determinism"): run ``i`` draws its random dispersions from
``numpy.random.default_rng(numpy.random.SeedSequence(seed).spawn(n_runs)[i])``, one uniform variate per
random dispersion in declared order, mapped through the distribution's inverse CDF. Run ``i`` is therefore
the same run whatever executor or worker runs it, and -- for ``sampling = "random"`` -- also whatever the
number of runs (run 7 of a 100-run campaign is run 7 of the 1000-run campaign with the same seed).

``sampling = "lhs"`` (Latin hypercube): run ``i``'s variate of dispersion ``j`` becomes
``(perm_j[i] + u_ij) / n_runs``, with one random permutation per dispersion drawn from
``SeedSequence(seed).spawn(n_runs + 1)[n_runs]``; every one of the ``n_runs`` equal-probability strata of
every dispersion then holds exactly one run (the design depends on ``n_runs``).

``levels`` dispersions form a full-factorial design: run ``i`` takes combination ``i mod K`` of the
``K = prod(len(values))`` combinations, in :func:`itertools.product` order (the last declared dispersion
varies fastest).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ahv.campaign.config import Campaign, Levels, _mutable, apply_path, field_info

__all__ = ["FORMAT_VERSION", "CampaignPlan", "run_seeds", "sample_values"]

FORMAT_VERSION = 1
"""Version of the campaign result layout (netCDF variables, shard files); part of the fingerprint."""

_U_EPS = 2.0**-54  # keeps u in (0, 1): rng.random() may return exactly 0


def run_seeds(seed: int, n_runs: int) -> list[np.random.SeedSequence]:
    """The per-run seed sequences, ``numpy.random.SeedSequence(seed).spawn(n_runs)``."""
    return np.random.SeedSequence(int(seed)).spawn(int(n_runs))


def sample_values(campaign: Campaign, n_runs: int, seed: int) -> np.ndarray:
    """Dispersion values of every run.

    Parameters
    ----------
    campaign : Campaign
        Dispersions and sampling mode.
    n_runs : int
        Number of runs, >= 1.
    seed : int
        Root seed.

    Returns
    -------
    ndarray, shape (n_runs, n_dispersions)
        Column ``j`` holds dispersion ``j``'s value per run (booleans as 0.0 / 1.0).

    Examples
    --------
    >>> from ahv.campaign.config import load_campaign
    >>> sample_values(load_campaign("fig4-corners"), 8, 0)[:3]
    array([[0.8, 0.8, 0.8],
           [0.8, 0.8, 1.2],
           [0.8, 1.2, 0.8]])
    """
    disp = campaign.dispersion
    out = np.empty((n_runs, len(disp)))
    random_cols = [j for j, d in enumerate(disp) if d.random]
    if random_cols:
        u = np.empty((n_runs, len(random_cols)))
        for i, ss in enumerate(run_seeds(seed, n_runs)):
            u[i] = np.random.default_rng(ss).random(len(random_cols))
        if campaign.sampling == "lhs":
            lhs_rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(n_runs + 1)[n_runs])
            for k in range(len(random_cols)):
                u[:, k] = (lhs_rng.permutation(n_runs) + u[:, k]) / n_runs
        u = np.clip(u, _U_EPS, 1.0 - _U_EPS)
        for k, j in enumerate(random_cols):
            out[:, j] = disp[j].ppf(u[:, k])
    level_cols = [j for j, d in enumerate(disp) if isinstance(d, Levels)]
    if level_cols:
        sizes = [len(disp[j].values) for j in level_cols]
        combo = np.arange(n_runs) % math.prod(sizes)
        for j, size, stride in zip(level_cols, sizes, _strides(sizes), strict=True):
            levels = np.asarray([float(v) for v in disp[j].values])
            out[:, j] = levels[(combo // stride) % size]
    return out


def _strides(sizes: list[int]) -> list[int]:
    strides, acc = [], 1
    for size in reversed(sizes):
        strides.append(acc)
        acc *= size
    return strides[::-1]


def _time_grid(base) -> np.ndarray:
    """Saved sample times of a complete run of ``base`` (as :func:`ahv.sim.simulate.simulate` saves them)."""
    dt = base.dt_s
    n_steps = round(base.duration_s / dt)
    save_every = max(1, round(1.0 / (dt * base.save_rate_hz)))
    return np.arange(n_steps // save_every + 1) * save_every * dt


@dataclass(frozen=True, eq=False)
class CampaignPlan:
    """Everything the driver needs to hand out runs and lay out the results.

    Build it with :meth:`build`. ``values[i, j]`` is dispersion ``j`` of run ``i``; :meth:`scenario_data`
    gives run ``i``'s scenario (a dict that :meth:`ahv.sim.scenario.Scenario.model_validate` accepts).
    """

    campaign: Campaign
    base: Any
    n_runs: int
    seed: int
    params: tuple[str, ...]
    is_bool: tuple[bool, ...]
    values: np.ndarray
    decimation: int
    channels: tuple[str, ...]
    time: np.ndarray
    fingerprint: str
    _base_data: dict[str, Any] = field(repr=False, default_factory=dict)

    @classmethod
    def build(cls, campaign: Campaign, runs: int | None = None, seed: int | None = None) -> CampaignPlan:
        """Plan ``campaign`` (``runs`` / ``seed`` override the file's values).

        Raises
        ------
        ConfigError
            ``runs < 1`` or a campaign that does not fit its base scenario.
        """
        if runs is not None or seed is not None:
            campaign = campaign.replace(runs=runs, seed=seed)
        base = campaign.base_scenario()
        campaign.check(base)
        n_runs, seed_ = campaign.n_runs, campaign.seed
        params = tuple(d.param for d in campaign.dispersion)
        is_bool = tuple(isinstance(field_info(base, p)[0], bool) for p in params)
        values = sample_values(campaign, n_runs, seed_)
        k = campaign.decimation(base)
        channels = campaign.output.channels if campaign.output.trajectories else ()
        time = _time_grid(base)[::k] if campaign.output.trajectories else np.empty(0)
        dump = campaign.model_dump(mode="json")
        if dump.get("controller") is None:  # the fingerprint of a campaign without one is as before
            dump.pop("controller", None)
        ident = {
            "format": FORMAT_VERSION,
            "campaign": dump,
            "base_scenario": base.to_dict(),
            "runs": n_runs,
            "seed": seed_,
        }
        digest = hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()
        return cls(
            campaign, base, n_runs, seed_, params, is_bool, values, k, tuple(channels), time, digest,
            _mutable(base.model_dump()),
        )  # fmt: skip

    def run_values(self, i: int) -> dict[str, float | bool]:
        """Dispersion values of run ``i``, ``param -> value``."""
        return {
            p: (bool(v) if b else float(v))
            for p, b, v in zip(self.params, self.is_bool, self.values[i], strict=True)
        }

    def scenario_data(self, i: int) -> dict[str, Any]:
        """Run ``i``'s scenario as a plain dict: the base with the run's dispersion values set."""
        data = copy.deepcopy(self._base_data)
        for path, value in self.run_values(i).items():
            apply_path(data, path, value)
        data["name"] = f"{self.base.name}-run{i}"
        return data

    def scenario(self, i: int):
        """Run ``i``'s validated scenario (raises :class:`~ahv.errors.ConfigError` when invalid)."""
        from pydantic import ValidationError

        from ahv.errors import ConfigError
        from ahv.sim.scenario import Scenario, format_validation_error

        try:
            return Scenario.model_validate(self.scenario_data(i))
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, f"run {i}")) from None

    def task(self, i: int, fault=None, *, controller: dict[str, Any] | None = None, index: int | None = None,
             channels: tuple[str, ...] | None = None):  # fmt: skip
        """The :class:`~ahv.campaign.worker.RunTask` of run ``i``.

        Parameters
        ----------
        i : int
            The run (its dispersion values).
        fault : Fault, optional
            Fault injection (tests).
        controller : dict, optional
            A complete ``[controller]`` table (a validated config's ``model_dump()``) flying this run instead
            of the base scenario's: the same dispersed run under another controller (``ahv tune``'s common
            random numbers).
        index : int, optional
            The task's index (default ``i``): the executors key their runs by it, so a caller that hands out
            the same run under several controllers gives each a distinct index.
        channels : tuple of str, optional
            Channels to return (default the campaign's; ``()``: metrics only).
        """
        from ahv.campaign.worker import RunTask

        data = self.scenario_data(i)
        if controller is not None:
            data["controller"] = copy.deepcopy(controller)
        keep = self.channels if channels is None else tuple(channels)
        return RunTask(i if index is None else index, data, keep, self.decimation, fault)

    def identity(self) -> dict[str, Any]:
        """What identifies the campaign's results (for the resume manifest and the netCDF attributes)."""
        return {
            "format_version": FORMAT_VERSION,
            "fingerprint": self.fingerprint,
            "name": self.campaign.name,
            "runs": self.n_runs,
            "seed": self.seed,
            "params": list(self.params),
            "channels": list(self.channels),
            "n_time": int(self.time.size),
        }
