"""The command line: exit codes, one-line errors, no partial output, info."""
import json
import os
import subprocess
import sys

import pytest

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "usdfracture", *args], capture_output=True, text=True, cwd=cwd)


def test_build_and_info(tmp_path):
    out = tmp_path / "c.usdc"
    res = run("build", EXAMPLE, "-n", "20", "--seed", "2", "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert "20 shards" in res.stdout
    info = run("info", str(out), "--json")
    assert info.returncode == 0, info.stderr
    report = json.loads(info.stdout)
    root = report["/World/Cube_fractured"]
    assert root["shards"] == 20 and root["seed"] == 2 and root["volume_error"] < 1e-6
    assert root["mass"] == pytest.approx(2400.0, rel=1e-5)
    bonds = int(res.stdout.split(" bonds")[0].split()[-1])
    assert root["bonds"] == bonds > 20 and root["decomposed_shards"] == 0


def test_version_and_a_json_summary(tmp_path):
    import usdfracture

    version = run("--version")
    assert version.returncode == 0 and version.stdout.strip() == f"usdfracture {usdfracture.__version__}"
    res = run("build", EXAMPLE, "-n", "6", "-o", str(tmp_path / "c.usdc"), "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)  # nothing but the JSON on stdout
    assert summary["shards"] == 6 and summary["out"] == str(tmp_path / "c.usdc")
    assert summary["volume"] == pytest.approx(summary["source_volume"], rel=1e-9)


def test_default_output_next_to_the_source(tmp_path):
    src = tmp_path / "cube.usda"
    src.write_text(open(EXAMPLE).read())
    res = run("build", str(src), "-n", "5", "-q")
    assert res.returncode == 0 and res.stdout == ""
    assert (tmp_path / "cube.fractured.usdc").exists()  # binary crate unless text is asked for
    assert (tmp_path / "cube.fractured.usdc.bonds.usdc").exists()


#: (arguments, words the one line on stderr says) of commands that must refuse their input
BAD_INPUT = [
    (["build", "missing.usda"], "missing.usda: no such file"),
    (["build", EXAMPLE, "-n", "0"], "at least 1"),
    (["build", EXAMPLE, "--prim", "/World/Looks"], "/World/Looks is a Scope, not a solid"),
    (["build", EXAMPLE, "--prim", "/World/Nope"], "no prim at /World/Nope"),
    (["build", EXAMPLE, "--bogus"], "unrecognized arguments: --bogus"),
    (["build", EXAMPLE, "-o", EXAMPLE], "overwrite the source"),
    (["build", EXAMPLE, "-o", "/nonexistent-dir/x.usda"], "does not exist"),
    (["build", EXAMPLE, "-o", "out.txt"], "must end in one of"),
    (["build", EXAMPLE, "--method", "impact", "--impact", "9,9,9"], "not inside or on the solid"),
    (["build", EXAMPLE, "--sites", "impact", "--impact", "9,9,9"], "not inside or on the solid"),
    (["build", EXAMPLE, "--impact", "0,0,0"], "--impact needs --method impact"),
    (["build", EXAMPLE, "--min-volume", "1"], "--min-volume must be less than 1, got 1.0"),
    (["build", EXAMPLE, "--seed", "3000000000"], "--seed must be at most 2147483647,"),
    (["build", EXAMPLE, "-n", "2000000"], "-n must be at most 1000000,"),
    (["info", "missing.usda"], "no such file"),
    (["info", EXAMPLE], "no fractured prim"),
]


def _main(args, capsys) -> tuple[int, str]:
    """(exit code, stderr) of the command line's ``main`` run in this process (argparse's refusals
    exit through SystemExit): the checks of a refused input need no interpreter of their own."""
    from usdfracture.cli import main

    try:
        code = main(list(args))
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("case", range(len(BAD_INPUT)),
                         ids=[" ".join("cube.usda" if x == EXAMPLE else x for x in a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_line_exit_2(tmp_path, monkeypatch, capsys, case):
    """Each refused command exits 2 with one line on stderr, no traceback, and writes nothing (run in
    this process; test_debug_shows_the_traceback and the runs below start the real command)."""
    args, words = BAD_INPUT[case]
    monkeypatch.chdir(tmp_path)
    code, stderr = _main(args, capsys)
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], stderr
    assert "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_unwritable_directory(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    # as root every directory passes the permission check; /proc still refuses new files
    target = locked if not os.access(locked, os.W_OK) else "/proc"
    try:
        res = run("build", EXAMPLE, "-o", os.path.join(str(target), "x.usda"))
        assert res.returncode == 2, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
        assert "not writable" in res.stderr or "cannot write in" in res.stderr
    finally:
        locked.chmod(0o700)


def test_not_a_usd_file(tmp_path):
    bad = tmp_path / "bad.usda"
    bad.write_text("this is not usd")
    res = run("build", str(bad), "-o", str(tmp_path / "o.usda"))
    assert res.returncode == 2 and "cannot be read as USD" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o.usda").exists()


@pytest.mark.parametrize("args", [["--debug", "build", "missing.usda"], ["build", "missing.usda", "--debug"]])
def test_debug_shows_the_traceback(tmp_path, args):
    res = run(*args, cwd=tmp_path)
    assert res.returncode != 0 and "Traceback" in res.stderr and "missing.usda: no such file" in res.stderr


def test_build_help_states_the_defaults_the_build_uses():
    """Every default in ``build --help`` is the one a build without that option uses: the parser's
    values are BuildOptions', and the strengths and density the help names are the constants."""
    import re

    from usdfracture.mechanics.bonds import COMPRESSIVE_RATIO, DEFAULT_TENSILE_PA, SHEAR_RATIO, Strength
    from usdfracture.cli import build_keywords, parser
    from usdfracture.options import DEFAULT_DENSITY_SI, build_options as library_options

    args = parser().parse_args(["build", "x.usda"])
    assert library_options(args.n, **build_keywords(args)) == library_options()
    env = dict(os.environ, COLUMNS="400")
    text = subprocess.run([sys.executable, "-m", "usdfracture", "build", "--help"], capture_output=True,
                          text=True, env=env).stdout
    text = re.sub(r"\n {20,}", " ", text)  # one line per option, its help after it
    help_defaults = dict(re.findall(r"^ +(--[a-z-]+|-n) \S+ +[^\n]*?[(;] ?default:? ([^);]+)", text, re.M))
    assert float(help_defaults["--strength"]) == DEFAULT_TENSILE_PA == Strength.from_options().tensile
    assert help_defaults["--compressive-strength"] == f"{COMPRESSIVE_RATIO:g}x the tensile"
    assert help_defaults["--shear-strength"] == f"{SHEAR_RATIO:g}x the tensile"
    assert help_defaults["--density"] == f"the --material's, else the source's, else {DEFAULT_DENSITY_SI:g}"
    for option in ("-n", "--seed", "--noise-frequency", "--noise-octaves", "--noise-roughness",
                   "--noise-resolution", "--resolution", "--method", "--noise", "--min-volume"):
        value = getattr(args, {"-n": "n"}.get(option, option[2:].replace("-", "_")))
        expected = value if isinstance(value, str) else f"{value:g}"
        assert help_defaults[option].split()[0].rstrip(":") == expected, option


def test_simulate_at_a_low_rate_samples_every_step_and_blames_only_given_options(tmp_path):
    """--hz below the default 60 samples per second bakes one sample per step (nothing blames an
    --fps nobody gave); an --fps above --hz that was given is refused by name."""
    from pxr import Sdf

    stage = tmp_path / "s.usdc"
    assert run("build", EXAMPLE, "-n", "3", "-o", str(stage), "-q").returncode == 0
    res = run("simulate", str(stage), "--hz", "4", "--seconds", "1", "-o", str(tmp_path / "b.usda"), "-q")
    assert res.returncode == 0, res.stderr
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "b.usda"))
    assert layer.timeCodesPerSecond == 4 and layer.endTimeCode - layer.startTimeCode == 4
    res = run("simulate", str(stage), "--hz", "30", "--fps", "31", "-o", str(tmp_path / "c.usda"))
    assert res.returncode == 2 and "--fps must be positive and at most --hz (30), got 31" in res.stderr
