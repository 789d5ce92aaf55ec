"""The command line's guards from Python (issue 24, items 11 and 12): sizes that would
exhaust the memory are refused before any work, with the command line's message, and a
non-finite setting is named with its value and range, as ``ridemap map`` names it.

The command line is the built `ridemap` binary: `RIDEMAP_BIN`, or target/release/ridemap
at the repository's root.
"""

import math
import os
import pathlib
import subprocess
import warnings

import pytest

import ridemap

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("RIDEMAP_BIN", str(ROOT / "target" / "release" / "ridemap"))


def cli_error(*args):
    """The command line's refusal of `args`: its message (exit code 2, nothing on stdout)."""
    out = subprocess.run([BIN, *args], capture_output=True, text=True)
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    assert out.stderr.startswith("error: ")
    return out.stderr[len("error: "):].strip()


def test_a_map_too_big_for_the_memory_is_refused():
    """`map(points=41, runs=1000000, duration=600)` aborted the interpreter (exit 134)
    where the command line refuses it; now the same refusal, as a ValueError."""
    with pytest.raises(ValueError, match=r"`memory` = .* GB is out of range") as e:
        ridemap.map(points=41, runs=1000000, duration=600)
    assert "fewer runs or cells" in str(e.value)
    # With a stated limit the message is the command line's, word for word.
    with pytest.raises(ValueError) as e:
        ridemap.map(points=41, runs=1000000, duration=600, max_memory="4G")
    assert str(e.value) == cli_error(
        "map", "--points", "41", "--runs", "1000000", "--duration", "600",
        "--max-memory", "4G", "--out", "/tmp/ridemap-never",
    )


def test_the_largest_grid_is_held_to_the_limit():
    """`points=501` grew without an error; it is held to the limit as the command line's."""
    with pytest.raises(ValueError) as e:
        ridemap.map(points=501, max_memory="256M")
    assert str(e.value) == cli_error(
        "map", "--points", "501", "--max-memory", "256M", "--out", "/tmp/ridemap-never",
    )
    with pytest.raises(ValueError, match=r"`max-memory` = lots"):
        ridemap.map(points=3, max_memory="lots")


def test_a_simulation_too_big_for_the_memory_is_refused():
    with pytest.raises(ValueError) as e:
        ridemap.simulate(1e3, 1e3, runs=1000000, duration=100, max_memory="10M")
    assert str(e.value) == cli_error(
        "simulate", "--ks", "1e3", "--cs", "1e3", "--runs", "1000000", "--duration", "100",
        "--max-memory", "10M",
    )


@pytest.mark.parametrize("value", [float("nan"), math.inf, -math.inf])
def test_a_non_finite_setting_is_named_with_its_range(value):
    """`map(duration=nan)` said "settings: expected value at line 1 column 38"; now the
    command line's message naming the field, the value and the range."""
    text = {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan")
    with pytest.raises(ValueError) as e:
        ridemap.map(points=3, duration=value)
    assert str(e.value) == cli_error("map", "--points", "3", f"--duration={text}",
                                     "--out", "/tmp/ridemap-never")
    assert "`duration` = " in str(e.value) and "must be finite and > 0 s" in str(e.value)
    # A setting without a flag, against a TOML file's (whose message adds the line).
    with pytest.raises(ValueError) as e:
        ridemap.map(points=3, dt=value)
    path = toml(f"dt = {text}")
    assert f"{e.value} ({path}, line 1)" == cli_error(
        "map", "--points", "3", "--config", path, "--out", "/tmp/ridemap-never")
    with pytest.raises(ValueError, match=r"`gd0` = "):
        ridemap.analytic(1e4, 1e3, road={"model": "iso8608", "gd0": value})
    with pytest.raises(ValueError) as e:
        ridemap.simulate(1e4, 1e3, dt=value)
    assert str(e.value) == cli_error("simulate", "--ks", "1e4", "--cs", "1e3", f"--dt={text}")


def toml(text):
    """A TOML file holding `text`."""
    path = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / f"ridemap-guards-{os.getpid()}.toml"
    path.write_text(text + "\n")
    return str(path)


def test_the_schemes_own_bias_is_a_warning():
    """As `ridemap simulate` warns on stderr: Euler at a step far too coarse for the car."""
    with pytest.warns(RuntimeWarning, match="bias of its own"):
        ridemap.simulate(1e5, 1e4, dt=4.75e-3, runs=2, duration=60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ridemap.simulate(2e4, 1.5e3, runs=2, duration=30)
