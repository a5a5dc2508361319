"""Benchmark the export: where the time goes, and the two end-to-end goals of issue 12.

    .venv/bin/python benchmarks/bench_export.py [--repeat 5] [--solution Fin3]

Prints, for fresh interpreters (subprocesses, like a user typing the command), the best of
``--repeat`` runs in wall-clock seconds and in CPU seconds (user + system, which a busy machine
inflates far less than wall time):

- ``python -c pass``: the interpreter's floor;
- ``import cadquery``: cadquery's own import, which the STEP export cannot avoid;
- the import of each library the export uses (numpy, manifold3d, lib3mf, matplotlib, trimesh);
- ``fin-designer export --solution NAME --no-step`` end to end (goal: < 0.8 s);
- ``fin-designer export --solution NAME`` with the STEP, and that minus ``import cadquery``
  (goal: <= 0.8 s).

Then, in this process (imports already paid), the time of each stage: layup, meshing, mesh
validation, 3MF write, 3MF strict re-read, STL write and re-read, PNG, build sheet, and for the
STEP the B-rep build, write and re-read. Output goes to a temporary directory.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this checkout's package, whichever directory the script runs from
GOAL_NO_STEP_S = 0.8
GOAL_STEP_OVER_CADQUERY_S = 0.8


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


class BenchError(Exception):
    """A measured command failed: the message is its own error line."""


def run_best(argv: list[str], repeat: int, env: dict, label: str = "") -> tuple[float, float]:
    """(best wall s, best CPU s) of ``repeat`` runs of ``argv`` in fresh interpreters.

    A run that exits non-zero raises :class:`BenchError` with the child's own last error line
    (its stderr is kept for that; a benchmark of a failing command means nothing)."""
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = _child_cpu(), time.perf_counter()
        proc = subprocess.run(argv, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              stdin=subprocess.DEVNULL, text=True, errors="replace")
        walls.append(time.perf_counter() - t0)
        cpus.append(_child_cpu() - c0)
        if proc.returncode != 0:
            lines = [line.strip() for line in proc.stderr.splitlines() if line.strip()]
            said = lines[-1] if lines else "(no error output)"
            raise BenchError(f"`{label or ' '.join(argv)}` failed (exit {proc.returncode}): {said}")
    return min(walls), min(cpus)


def stages(solution_name: str, out: Path) -> list[tuple[str, float]]:
    """Seconds per export stage in this process (imports done first, so they are not counted)."""
    from fin_designer import export as ex
    from fin_designer.export import buildsheet, preview, stl, threemf
    from fin_designer.geometry import Planform, build_solid, layout, layup_from_calibration, validate_solid
    from fin_designer.optimize.solutions import load_solutions

    timings = []

    def timed(label, fn, *a, **k):
        t = time.perf_counter()
        value = fn(*a, **k)
        timings.append((label, time.perf_counter() - t))
        return value

    sol = load_solutions().get(solution_name)
    plan = timed("resolve inputs + layup + mesh + validate (prepare)", ex.prepare, sol, predict=False)
    timed("  layup (snap to an allowed core)", layup_from_calibration, sol.design, plan.robot, plan.calibration,
          plan.printer)
    outline = layout(Planform(plan.outline.planform.length_m, plan.outline.planform.height_m), plan.outline.mount)
    solid = timed("  meshing (manifold3d bodies)", build_solid, outline, plan.layup, plan.roles)
    timed("  mesh validation (manifold3d + numpy)", validate_solid, solid)
    colors = plan.colors
    path = timed("3MF write (lib3mf)", threemf.write_3mf, out / "f.3mf", plan.solid, colors, "F", {"Title": "F"})
    timed("3MF strict re-read and check (lib3mf)", threemf.check_export, path, plan)
    for material in plan.solid.materials():
        p = timed(f"STL write {material}", stl.write_stl, out / f"f-{material}.stl", plan.solid, material)
        timed(f"STL re-read and check {material}", stl.check_export, p, plan, material)
    timed("PNG preview (Pillow)", preview.write_png, out / "f.png", plan.solid, plan.layup, colors, "F")
    sheet = timed("build sheet dict", buildsheet.build_sheet, plan, solution_source="", files={}, checks={},
                  step=False)
    timed("build sheet JSON + Markdown", lambda: (buildsheet.write_json(out / "f.json", sheet),
                                                 buildsheet.write_markdown(out / "f.md", sheet)))
    t = time.perf_counter()
    import cadquery  # noqa: F401

    timings.append(("import cadquery (in this process)", time.perf_counter() - t))
    from fin_designer.export import step as step_mod
    from fin_designer.geometry import brep

    densities = {m: mat.density_kg_m3 for m, mat in plan.materials.items()}
    assy = timed("STEP B-rep assembly (cadquery)", brep.build_assembly, plan.outline, plan.layup, plan.roles, colors,
                 densities, "F")
    timed("STEP write (OCCT)", brep.save_step, assy, out / "f.step")
    timed("STEP re-read and check (OCCT)", step_mod.check_export, out / "f.step", plan)
    return timings


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="fresh-interpreter runs per command (best is shown)")
    ap.add_argument("--solution", default="Fin3", help="named solution to export (default Fin3)")
    args = ap.parse_args(argv)
    try:
        return _measure(args)
    except BenchError as exc:
        print(f"bench_export: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # the in-process stages: one line, as the CLI would say it
        from fin_designer.errors import FinDesignerError

        if not isinstance(exc, FinDesignerError):
            raise
        print(f"bench_export: error: {exc}", file=sys.stderr)
        return 1


def _measure(args) -> int:
    env = dict(os.environ, FIN_DESIGNER_ROOT=os.environ.get("FIN_DESIGNER_ROOT", str(ROOT)))
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        cmds = [("python -c pass", [py, "-c", "pass"])]
        for lib in ("numpy", "manifold3d", "lib3mf", "matplotlib.figure", "trimesh", "cadquery"):
            cmds.append((f"import {lib}", [py, "-c", f"import {lib}"]))
        cmds += [(f"export --solution {args.solution} --no-step",
                  [py, "-m", "fin_designer", "export", "--solution", args.solution, "--no-step", "--out", tmp]),
                 (f"export --solution {args.solution} (with STEP)",
                  [py, "-m", "fin_designer", "export", "--solution", args.solution, "--out", tmp])]
        results = {}
        print(f"fresh interpreters, best of {args.repeat} (wall s / CPU s):")
        for label, argv in cmds:
            results[label] = run_best(argv, args.repeat, env, label)
            print(f"  {label:<44} {results[label][0]:7.3f} / {results[label][1]:7.3f}")
        no_step = results[f"export --solution {args.solution} --no-step"]
        with_step = results[f"export --solution {args.solution} (with STEP)"]
        cq = results["import cadquery"]
        over = (with_step[0] - cq[0], with_step[1] - cq[1])
        def verdict(value, goal):
            return "met" if value <= goal else "NOT met"

        print(f"goal 1: --no-step end to end < {GOAL_NO_STEP_S} s: {no_step[0]:.3f} s wall "
              f"({verdict(no_step[0], GOAL_NO_STEP_S)}), {no_step[1]:.3f} s CPU ({verdict(no_step[1], GOAL_NO_STEP_S)})")
        print(f"goal 2: with STEP minus import cadquery <= {GOAL_STEP_OVER_CADQUERY_S} s: {over[0]:.3f} s wall "
              f"({verdict(over[0], GOAL_STEP_OVER_CADQUERY_S)}), {over[1]:.3f} s CPU "
              f"({verdict(over[1], GOAL_STEP_OVER_CADQUERY_S)})")
        print("(on an idle machine wall time is CPU time plus a little I/O; with the load average above the "
              "number of cores, trust the CPU figures)")
        os.environ["FIN_DESIGNER_ROOT"] = env["FIN_DESIGNER_ROOT"]
        print("\nstages in one process (imports already paid), s:")
        for label, seconds in stages(args.solution, Path(tmp)):
            print(f"  {label:<52} {seconds:7.3f}")
    print(f"\nload average while measuring: {', '.join(f'{x:.2f}' for x in os.getloadavg())} "
          f"on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
