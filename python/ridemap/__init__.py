"""ridemap from Python: exact values, simulation and response maps of a quarter car.

Settings are the command line's (``ridemap map --help`` lists them, with their defaults and
units): keyword arguments take the TOML file's keys, for example ``ridemap.map(points=9,
runs=3, duration=60, controllers=["passive", "skyhook"], road={"model": "iso8608:C"})``.
Bad settings raise ``ValueError`` with the command line's message. As the command line,
``map`` and ``simulate`` refuse a run estimated to need more memory than the system has
available, or than ``max_memory`` (``"4G"``, ``"512M"``: the command line's
``--max-memory``), before it starts. The computation runs with the GIL released, on every
core.

Units: every array carries its unit in ``attrs["units"]`` (xarray) or in the objective
tables of the map's ``attrs``; on the study's white road the objectives are per unit road
PSD (see each ``long_name``), on an ISO 8608 road absolute SI values.
"""

import json
import math

import numpy as np

from . import _ridemap

__all__ = ["analytic", "simulate", "map", "optimize"]
__version__ = _ridemap.__version__


def _plain(value):
    """`value` for JSON, which has no NaN or infinity: those as ``{"__float__": "nan"}``
    (``"inf"``, ``"-inf"``), so that the settings' checks name them as the command line's."""
    if isinstance(value, float) and not math.isfinite(value):
        return {"__float__": "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _settings(kwargs):
    return json.dumps(_plain(kwargs), allow_nan=False)


def _pairs(ks, cs):
    k, c = np.broadcast_arrays(np.asarray(ks, dtype=float), np.asarray(cs, dtype=float))
    return k.shape, list(zip(k.ravel().tolist(), c.ravel().tolist()))


def analytic(ks, cs, **settings):
    """The passive car's exact objectives at every ``(ks, cs)`` (numpy arrays broadcast
    together): a dict of arrays of the broadcast shape, one per objective of the road
    (``rms_h1``, ``roadhold``, ... on the white road; ``acc_w_rms``, ... on an ISO 8608
    road). ``settings``: ``ms``, ``mu``, ``kt`` (kg, kg, N/m) and ``road`` (a dict of the
    TOML ``[road]`` keys)."""
    shape, points = _pairs(ks, cs)
    out = _ridemap.analytic(points, _settings(settings))
    return {name: np.asarray(v).reshape(shape) for name, v in out.items()}


def simulate(ks, cs, **settings):
    """Simulated time-domain objectives at every ``(ks, cs)`` (broadcast together), each
    with ``<name>_se`` and, where the model gives it, ``<name>_exact`` (the passive car's,
    and on an ISO 8608 road the ``active-lqr`` car's time-domain objectives, as ``ridemap
    simulate``): a dict of arrays.
    ``settings``: ``control`` (default ``"passive"``), ``runs`` (7), ``duration`` (600 s),
    ``dt`` (1e-4 s), ``integrator`` (``"euler"``), ``seed`` (1), ``burn_in`` (``"auto"``
    or seconds), ``floor``, ``ceiling``, ``alpha``, and the car and road as for
    :func:`analytic`."""
    shape, points = _pairs(ks, cs)
    out = _ridemap.simulate(points, _settings(settings))
    return {name: np.asarray(v).reshape(shape) for name, v in out.items()}


def map(**settings):  # noqa: A001 - the command's name
    """A response map as an ``xarray.Dataset`` with dims ``controller``, ``k_s``, ``c_s``:
    every objective and its ``<name>_se`` over all three, the passive car's exact
    ``<name>_exact`` over ``(k_s, c_s)``, and where they apply ``feasible`` (constraints) or
    ``runs``, ``duration`` and ``<name>_hw`` (a precision target), each with ``units`` and
    ``long_name``. The same variables, numbers and attributes as the ``map.nc`` that
    ``ridemap map`` writes with the same settings."""
    import xarray as xr

    meta, grids = _ridemap.map(_settings(settings))
    meta = json.loads(meta)
    coords = {"controller": ("controller", meta["controllers"])}
    for a in meta["axes"]:
        attrs = {"units": a["units"], "long_name": a["long_name"]}
        coords[a["name"]] = (a["name"], np.asarray(grids[a["name"]]), attrs)
    shape = {"controller": len(meta["controllers"])}
    shape.update({a["name"]: len(grids[a["name"]]) for a in meta["axes"]})
    data = {}
    for v in meta["variables"]:
        attrs = {"units": v["units"], "long_name": v["long_name"]}
        if v["estimate"] is not None:
            attrs["estimate"] = v["estimate"]
        dims = tuple(v["dims"])
        values = np.asarray(grids[v["name"]]).reshape([shape[d] for d in dims])
        data[v["name"]] = (dims, values, attrs)
    return xr.Dataset(data, coords=coords, attrs=meta["attrs"])


def optimize(control="passive", objective="rms_h1", exact=False, final_runs=None, **settings):
    """The continuous optimum of ``objective`` for the law ``control``, as the command
    line's ``optimize``: Nelder–Mead over (ln k_s, ln c_s) inside the start map's box (9 × 9
    unless ``points`` is given), from its best cell. ``exact=True`` uses the passive car's
    exact values; otherwise the optimum is re-evaluated over ``final_runs`` roads (default
    4 × ``runs``). A dict of the fields of ``ridemap optimize --json`` but its wall time:
    ``k_s`` (N/m), ``c_s`` (N·s/m), ``value`` and ``value_se`` (in ``unit``), ``converged``,
    ``on_boundary``, ``start`` (the best cell), ``simulated_s``, ..."""
    return json.loads(_ridemap.optimize(control, objective, exact, final_runs, _settings(settings)))
