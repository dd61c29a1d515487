"""Start-up times of ``hrt`` and ``hrt-gui``, wall clock, each in a fresh interpreter.

Every figure is the wall time of a new process, as the operator starts it, against
baselines measured in the same run: a bare interpreter (``python -c pass``), one that
imports numpy and scipy (``python -c "import numpy, scipy"``), and for ``hrt iterate`` one
that imports what it still imports beyond those (``python -c "import numpy, scipy.signal,
numba"``: scipy.signal for the forecast problem of the check before the shot,
``hrt_gui/learning/model_based/problem.py``, the compiled kernels). Its filters and the
check's frequency responses no longer import scipy.signal, scipy.ndimage or python-control
(:mod:`hrt_gui.signals.iir`, :mod:`hrt_gui.signals.running`,
:mod:`hrt_gui.model.frequency`).

* ``hrt --help``: the parser is built without numpy (goal: at most 0.3 s over the bare
  interpreter).
* ``hrt iterate`` (linear method): one learning iteration on a simulated 5 m/s record
  with the physical-estimate model (goal: 1.5 s on the second call).
* ``hrt-gui --screenshot`` (start window): Qt's import, the window built and rendered
  offscreen (goal: 2 s).
* ``hrt-gui --startup-probe`` (start window) and ``hrt-gui --demo --startup-probe`` (the
  demo loading in the background): from the moment this process starts the new one to
  the first event-loop tick after the window is shown, which the new process reports as
  wall-clock time (:func:`hrt_gui.gui.app.run_startup_probe`; goal: 1.5 s warm).
* ``hrt-gui --demo --screenshot``: the demo built, every panel's fit and two
  iterations run and waited for, then rendered (no goal: the user guide's pictures).

The machine may be shared: each figure's note gives the 1-minute load average just
before it was measured (``os.getloadavg``); repeat the run when it is high.

*Cold* is the first run with an empty numba cache (``NUMBA_CACHE_DIR`` pointed at a new
temporary folder: every kernel compiled); *warm* is the best of the following runs
with that cache filled. The inputs of ``hrt iterate`` are made first: the record by
``hrt simulate specimen``, the model from the reference machine's datasheet (eq. 15),
nothing of the virtual machine's truth.

Run: ``python -m benchmarks startup``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from benchmarks.common import Result, ms_result

REPO_ROOT = Path(__file__).resolve().parent.parent
#: Warm runs per figure; the best is reported (other processes only ever add time).
WARM_RUNS = 3
HELP_GOAL_S = 0.3
ITERATE_GOAL_S = 1.5
START_WINDOW_GOAL_S = 2.0
INTERACTIVE_GOAL_S = 1.5
PROBE_PREFIX = "interactive_at_unix_s"


def _environment(cache_dir: Path, home: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(REPO_ROOT),
        NUMBA_CACHE_DIR=str(cache_dir),
        QT_QPA_PLATFORM="offscreen",
        # QSettings, the autosave and the log of the GUI go to the temporary folder.
        XDG_CONFIG_HOME=str(home / "config"),
        XDG_STATE_HOME=str(home / "state"),
        XDG_DATA_HOME=str(home / "data"),
        XDG_CACHE_HOME=str(home / "cache"),
    )
    env.pop("HRT_DISABLE_JIT", None)
    return env


def _wall_s(args: Sequence[str], env: dict[str, str], cwd: Path) -> float:
    """Wall time of one process; it must succeed."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({done.returncode}): {done.stderr[-800:]}")
    return elapsed


def _interactive_s(args: Sequence[str], env: dict[str, str], cwd: Path) -> float:
    """Seconds from starting ``hrt-gui --startup-probe`` to its window's first event tick."""
    start = time.time()  # the probe reports time.time() too: one clock for both ends
    done = subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True, text=True)
    lines = [line for line in done.stdout.splitlines() if line.startswith(PROBE_PREFIX)]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"{' '.join(args)} failed ({done.returncode}): {done.stderr[-800:]}")
    return float(lines[-1].split()[1]) - start


def _cold_and_warm(
    args: Sequence[str],
    env: dict[str, str],
    cwd: Path,
    measure: Callable[[Sequence[str], dict[str, str], Path], float] = _wall_s,
) -> tuple[float, float]:
    cold = measure(args, env, cwd)
    warm = min(measure(args, env, cwd) for _ in range(WARM_RUNS))
    return cold, warm


def _load() -> str:
    """The 1-minute load average now, for a figure's note."""
    return f"load {os.getloadavg()[0]:.1f}"


def _iterate_inputs(folder: Path, env: dict[str, str]) -> list[str]:
    """Model, drive and record files for ``hrt iterate``; its arguments."""
    from hrt_gui.identification.physical import initial_model
    from hrt_gui.io.model_file import write_model
    from hrt_gui.model.parameters import load_reference_machine

    write_model(folder / "model.json", initial_model(load_reference_machine()))
    record = folder / "record.csv"
    simulate = ["simulate", "specimen", "--velocity", "5", "--breaking-force", "50000"]
    _wall_s(["-m", "hrt_gui", *simulate, "-o", str(record)], env, folder)
    files = ["--model", "model.json", "--drive", str(record), "--record", str(record)]
    options = ["--velocity", "5", "--method", "linear", "-o", "next.csv", "--force"]
    return ["-m", "hrt_gui", "iterate", *files, *options]


def bench_startup() -> list[Result]:
    results: list[Result] = []
    with tempfile.TemporaryDirectory(prefix="hrt-bench-startup-") as tmp:
        folder = Path(tmp)
        env = _environment(folder / "numba-cache", folder)
        bare = min(_wall_s(["-c", "pass"], env, folder) for _ in range(WARM_RUNS))
        numeric = min(_wall_s(["-c", "import numpy, scipy"], env, folder) for _ in range(WARM_RUNS))
        results.append(ms_result("baseline: python -c pass", bare, note=_load()))
        results.append(ms_result("baseline: python -c 'import numpy, scipy'", numeric))
        floor_code = "import numpy, scipy.signal, numba"
        floor = min(_wall_s(["-c", floor_code], env, folder) for _ in range(WARM_RUNS))
        results.append(ms_result(f"baseline: python -c '{floor_code}'", floor))

        # Cold for each command: the numba cache emptied into a new folder before it.
        env = _environment(folder / "cache-help", folder)
        load = _load()
        cold, warm = _cold_and_warm(["-m", "hrt_gui", "--help"], env, folder)
        for label, seconds in (("cold", cold), ("warm", warm)):
            results.append(
                ms_result(
                    f"hrt --help ({label})",
                    seconds,
                    baseline_name="bare python",
                    baseline_s=bare,
                    goal=f"<= bare + {HELP_GOAL_S * 1e3:.0f} ms",
                    met=seconds <= bare + HELP_GOAL_S,
                    note=load,
                )
            )

        env = _environment(folder / "cache-iterate", folder)
        iterate = _iterate_inputs(folder, _environment(folder / "cache-inputs", folder))
        load = _load()
        cold, warm = _cold_and_warm(iterate, env, folder)
        results.append(
            ms_result(
                "hrt iterate linear (cold: first call, empty numba cache)",
                cold,
                baseline_name="numpy+scipy",
                baseline_s=numeric,
                note=load,
            )
        )
        results.append(
            ms_result(
                "hrt iterate linear (warm: second call)",
                warm,
                baseline_name="its imports",
                baseline_s=floor,
                goal=f"<= {ITERATE_GOAL_S * 1e3:.0f} ms",
                met=warm <= ITERATE_GOAL_S,
                note=load,
            )
        )

        env = _environment(folder / "cache-gui", folder)
        start = ["-m", "hrt_gui.gui.app", "--screenshot", str(folder / "start.png")]
        load = _load()
        cold, warm = _cold_and_warm(start, env, folder)
        for label, seconds in (("cold", cold), ("warm", warm)):
            results.append(
                ms_result(
                    f"hrt-gui --screenshot, start window ({label})",
                    seconds,
                    baseline_name="numpy+scipy",
                    baseline_s=numeric,
                    goal=f"<= {START_WINDOW_GOAL_S * 1e3:.0f} ms",
                    met=seconds <= START_WINDOW_GOAL_S,
                    note=load,
                )
            )

        for label, extra in (("start window", []), ("demo loading", ["--demo"])):
            env = _environment(folder / f"cache-probe-{len(extra)}", folder)
            probe = ["-m", "hrt_gui.gui.app", "--startup-probe", *extra]
            load = _load()
            cold, warm = _cold_and_warm(probe, env, folder, _interactive_s)
            for run, seconds in (("cold", cold), ("warm", warm)):
                results.append(
                    ms_result(
                        f"hrt-gui interactive, {label} ({run})",
                        seconds,
                        baseline_name="numpy+scipy",
                        baseline_s=numeric,
                        goal=f"<= {INTERACTIVE_GOAL_S * 1e3:.0f} ms",
                        met=seconds <= INTERACTIVE_GOAL_S,
                        note=f"{load}; first event-loop tick after show",
                    )
                )

        env = _environment(folder / "cache-demo", folder)
        demo = ["-m", "hrt_gui.gui.app", "--demo", "--screenshot", str(folder / "demo.png")]
        load = _load()
        cold = _wall_s(demo, env, folder)
        warm = _wall_s(demo, env, folder)  # one warm run: it takes tens of seconds
        for label, seconds in (("cold", cold), ("warm", warm)):
            results.append(
                ms_result(
                    f"hrt-gui --demo --screenshot ({label})",
                    seconds,
                    baseline_name="numpy+scipy",
                    baseline_s=numeric,
                    note=f"{load}; waits for the demo's fits and two iterations",
                )
            )
    return results


BENCHMARKS = [bench_startup]
