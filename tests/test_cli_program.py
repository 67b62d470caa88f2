"""The program entry (cli.main.run, issue 13 item 4): the same output and exit status as main(), the collector
back on for every command but the short analytic ones, and `solve` loading no module it does not use."""
import json
import subprocess
import sys

from impactdamper.cli.main import main

SOLVE = ["solve", "--d0", "1.6", "--rm", "0.08", "--chi", "0.8", "--json"]


def program(argv, code="from impactdamper.cli.main import run; run()"):
    """`python -m impactdamper ARGV` (which calls run()), or the given code with sys.argv set."""
    return subprocess.run([sys.executable, "-c", f"import sys; sys.argv = {['impactdamper'] + argv!r}; {code}"],
                          capture_output=True, text=True, timeout=300)


def test_program_prints_what_main_returns(capsys):
    assert main(SOLVE) == 0
    in_process = capsys.readouterr().out
    r = program(SOLVE)
    assert r.returncode == 0, r.stderr
    assert r.stdout == in_process  # byte for byte
    assert json.loads(r.stdout)["valid"] is True


def test_program_exit_status():
    r = program(["solve", "--d0", "1.0", "--rm", "0.08", "--chi", "7"])  # chi > 1: an input error
    assert r.returncode == 2 and r.stderr.startswith("error:")
    r = subprocess.run([sys.executable, "-m", "impactdamper", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("impactdamper ")


PROBE = """
import gc
from impactdamper.cli import main as m
def probe(args):
    print(gc.isenabled())
    return 0
m.cmd_solve = m.cmd_limit_cycle = m.cmd_simulate = m.cmd_sweep = probe
m.run()
"""


def test_collector_back_on_for_long_commands(tmp_path):
    for argv, on in [(["solve", "--d0", "1", "--rm", "0.08", "--chi", "0.8"], False),
                     (["limit-cycle"], False),
                     (["simulate", "--d0", "1", "--rm", "0.08", "--chi", "0.8"], True),
                     (["sweep", "--d0", "1", "--rm", "0.08", "--chi", "0.8", "--out", str(tmp_path / "s.csv")], True)]:
        r = program(argv, PROBE)
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip() == str(on), (argv, r.stdout)


def test_solve_loads_only_what_it_needs():
    r = program(SOLVE, "from impactdamper.cli.main import main; main(); "
                       "print(' '.join(sorted(sys.modules)), file=sys.stderr)")
    assert r.returncode == 0, r.stderr
    loaded = set(r.stderr.split())
    assert "impactdamper.runtime.analytic" in loaded  # the listing is the solving process's
    for name in ("matplotlib", "pandas", "dask", "sympy", "jinja2", "scipy.signal", "scipy.integrate",
                 "impactdamper.runtime.sweep", "impactdamper.runtime.simulate", "impactdamper.runtime.integrator",
                 "impactdamper.runtime.dop853", "impactdamper.runtime.orbit", "impactdamper.runtime.plots",
                 "impactdamper.generated.oscillator"):
        assert name not in loaded, name
