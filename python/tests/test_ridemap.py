"""The Python package against the command line and the exact solution.

The command line is the built `ridemap` binary: `RIDEMAP_BIN`, or target/release/ridemap
at the repository's root (`.ci/run` builds it before these tests).
"""

import json
import math
import os
import pathlib
import subprocess
import threading

import numpy as np
import pytest
import xarray as xr

import ridemap

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("RIDEMAP_BIN", str(ROOT / "target" / "release" / "ridemap"))


def cli(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True).stdout


def test_map_equals_the_command_lines_map(tmp_path):
    """The issue's check: the same settings give the CLI's numbers, bit for bit, with units."""
    ds = ridemap.map(points=5, runs=2, duration=20)
    assert dict(ds.sizes) == {"controller": 3, "k_s": 5, "c_s": 5}
    assert list(ds.controller.values) == ["passive", "skyhook", "groundhook"]
    out = tmp_path / "map"
    cli("map", "--points", "5", "--runs", "2", "--duration", "20", "--out", str(out))
    same_as_file(ds, out / "map.nc")
    assert ds.rms_h1.attrs["units"] == "rad/s" and ds.k_s.attrs["units"] == "N/m"


def same_as_file(ds, path):
    """`ds` holds `path`'s variables, values (bit for bit), attributes and description."""
    ref = xr.open_dataset(path)
    assert set(ref.data_vars) == set(ds.data_vars)
    for name in list(ref.data_vars) + ["k_s", "c_s"]:
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)
        for key, value in ref[name].attrs.items():
            assert ds[name].attrs[key] == value, (name, key)
    assert list(ds.controller.values) == list(ref.controller.values)
    assert ds.attrs == ref.attrs


def test_a_precision_map_equals_the_command_lines(tmp_path):
    """A precision-targeted map carries each cell's runs, run length and half-widths, as
    the CLI's map.nc does, and every targeted half-width meets the target or the cap."""
    ds = ridemap.map(points=3, precision="20%", max_runs=8, controllers=["passive", "skyhook"])
    out = tmp_path / "map"
    cli("map", "--points", "3", "--precision", "20%", "--max-runs", "8",
        "--controllers", "passive,skyhook", "--out", str(out))
    same_as_file(ds, out / "map.nc")
    met = (ds.rms_h1_hw <= 0.2 * np.abs(ds.rms_h1)) | (ds.runs == 8)
    assert bool(met.all())
    assert ds.rms_h1_hw.attrs["units"] == "rad/s" and ds.duration.attrs["units"] == "s"


def test_analytic_broadcasts_and_equals_the_command_line():
    ks = np.array([[1e4], [2e4]])
    cs = np.array([600.0, 1500.0, 4000.0])
    values = ridemap.analytic(ks, cs)
    assert values["rms_h1"].shape == (2, 3)
    ref = json.loads(cli("analytic", "--ks", "20000", "--cs", "1500", "--json"))
    for name, v in values.items():
        assert v[1, 1] == ref[name], name
    # A physics check independent of the code: the body's resonance lies near the
    # sprung mass on the series springs, sqrt(k_s k_t / (k_s + k_t) / M_s) / 2π.
    k, kt, ms = 1e4, 1e5, 250.0
    f = math.sqrt(k * kt / (k + kt) / ms) / (2 * math.pi)
    light = ridemap.analytic(k, 300.0)
    assert abs(light["peak_hz"] - f) / f < 0.05


def test_simulate_agrees_with_the_exact_solution():
    """Passive simulation against the exact (Lyapunov) values: within 4 standard errors."""
    s = ridemap.simulate([1e4, 3e4], [1500.0, 3000.0], runs=8, duration=60, seed=3)
    for name in ("ms_disp", "ms_acc"):
        z = (s[name] - s[f"{name}_exact"]) / s[f"{name}_se"]
        assert np.all(np.abs(z) < 4), (name, z)


def test_simulate_defaults_are_the_command_lines():
    """With only a duration given, the numbers of `ridemap simulate` with its defaults
    (runs, step, seed, burn-in, bounds), bit for bit, for a passive and a semi-active law."""
    for control in ("passive", "groundhook"):
        got = ridemap.simulate(2e4, 1500.0, control=control, duration=20)
        ref = json.loads(cli("simulate", "--ks", "20000", "--cs", "1500", "--control",
                             control, "--duration", "20", "--json"))
        assert set(got) == set(ref), control
        for name, v in ref.items():
            assert got[name] == v, (control, name)
    # The LQR car on a physical road, with its exact (Lyapunov) values beside the estimates.
    got = ridemap.simulate(2e4, 1500.0, control="active-lqr", duration=20, runs=2,
                           road={"model": "iso8608:C"})
    ref = json.loads(cli("simulate", "--ks", "20000", "--cs", "1500", "--control",
                         "active-lqr", "--road", "iso8608:C", "--duration", "20", "--runs",
                         "2", "--json"))
    assert "acc_w_rms_exact" in ref and set(got) == set(ref)
    for name, v in ref.items():
        assert got[name] == v, ("active-lqr", name)


def test_bad_input_raises_the_command_lines_message():
    with pytest.raises(ValueError, match=r"`points` = 1 is out of range"):
        ridemap.map(points=1)
    with pytest.raises(ValueError, match="unknown field `pointz`"):
        ridemap.map(pointz=3)
    with pytest.raises(ValueError, match=r"`ks` = -1 is out of range"):
        ridemap.analytic(-1.0, 100.0)


def test_the_gil_is_released_while_mapping():
    """Another Python thread runs while a map computes."""
    done = threading.Event()
    ticks = 0

    def work():
        ridemap.map(points=7, runs=2, duration=30, controllers=["passive", "skyhook"])
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks += 1
    t.join()
    assert ticks > 10_000, ticks


def test_optimize_equals_the_command_line():
    """The exact road-holding optimum, as `ridemap optimize --exact --json` gives it."""
    got = ridemap.optimize(control="passive", objective="roadhold", exact=True)
    ref = json.loads(cli("optimize", "--control", "passive", "--objective", "roadhold",
                         "--exact", "--json"))
    assert set(got) == set(ref) - {"seconds"}
    for key in got:
        assert got[key] == ref[key], key
    assert got["unit"] == "-" and got["converged"]
    with pytest.raises(ValueError, match=r"`objective` = comfort is out of range"):
        ridemap.optimize(objective="comfort")
