"""The pilots of docs/fidelity.md: every hypothesis, before/after on the same run keys.

    .venv/bin/python benchmarks/fidelity/pilots.py              # all pilots (about 4 min)
    .venv/bin/python benchmarks/fidelity/pilots.py F1 F3        # some of them
    .venv/bin/python benchmarks/fidelity/pilots.py --seeds 12   # every seed of every mission

Each pilot runs `_harness.py` (one process per block, so the pilot-only switches stay in
that process) on the frozen manifests of Exp.2/3/6/9 (frozen into --manifests-dir first when
missing: `mira freeze EXP --manifests-dir DIR`, which never touches ./manifests), and prints
one markdown table per block: seed-level success and robust (all seeds) success in %,
mean wall time per mission (ms), collision checks, edges and feedback nodes added. Every
configuration pins the readings it tests through overrides, so the tables do not depend on
which reading is the default.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PY = sys.executable

OLD_G = {"priors.lam": 0.25}   # the spec's first geometry reading (narrowness-weighted band)
NEW_G = {"priors.lam": 1.0}    # the adopted reading: the band itself
CAND = {"neighbours": "candidates"}
ACC = {"neighbours": "accepted"}


def o(*dicts, **kw) -> dict:
    out: dict = {}
    for d in dicts:
        out.update(d)
    out.update({k.replace("__", "."): v for k, v in kw.items()})
    return out


def c(label: str, algo: str, ov: dict | None = None) -> str:
    return f"{label}={algo}:{json.dumps(ov)}" if ov else f"{label}={algo}"


E3 = ("exp3", "ceiling-40")
E2 = ("exp2", None)
E6C = ("exp6", "cumulative")
E6L = ("exp6", "leave-one-out")
E9 = ("exp9", "core")

# pilot -> list of (title, (experiment, condition), extra harness flags, configs)
PILOTS: dict[str, list] = {
    "F1": [
        ("k nearest, Exp.3 ceiling 40 (adopted g)", E3, [], [
            c(f"{a} {r}", a, rule) for a in ("prm", "prm-star", "mission-static",
                                              "structure-prm", "mira-prm")
            for r, rule in (("candidates", CAND), ("accepted", ACC))]),
        ("k nearest, Exp.2 patrol N0 = 70 (adopted g)", E2, [], [
            c(f"{a} {r}", a, rule) for a in ("prm", "mission-only", "feedback-only", "mira-prm")
            for r, rule in (("candidates", CAND), ("accepted", ACC))]),
        ("k nearest, Exp.6 cumulative (adopted g)", E6C, [], [
            c(f"{a} {r}", a, rule) for a in ("uniform-prm", "structure-prm", "mira-prm")
            for r, rule in (("candidates", CAND), ("accepted", ACC))]),
        ("k nearest, Exp.9 core ceiling 120 (adopted g)", E9, [], [
            c(f"{a} {r}", a, rule) for a in ("prm", "prm-star", "mira-prm")
            for r, rule in (("candidates", CAND), ("accepted", ACC))]),
    ],
    "F2": [
        (f"reserved poses, Exp.3 ceiling 40, {name}", E3, flags, [
            c(a, a, dict(NEW_G) if a in ("mission-static", "structure-prm") else None)
            for a in ("prm", "prm-star", "mission-static", "structure-prm")])
        for name, flags in (("reserved poses like every node", []),
                            ("pilot-only: reserved poses get k accepted", ["--reserved-accepted"]))
    ] + [
        (f"reserved poses, Exp.2, {name}", E2, flags, [c("prm", "prm"),
                                                       c("mission-only", "mission-only")])
        for name, flags in (("reserved poses like every node", []),
                            ("pilot-only: reserved poses get k accepted", ["--reserved-accepted"]))
    ],
    "F3": [
        ("geometry prior, Exp.6 cumulative (candidates)", E6C, [], [
            c("uniform-prm", "uniform-prm"),
            *[c(f"structure-prm lam {lam}", "structure-prm", {"priors.lam": lam})
              for lam in (0.25, 0.55, 0.6, 0.7, 0.8, 1.0)],
            c("structure-prm lam 0.25 d0 4", "structure-prm", {"priors.lam": 0.25,
                                                               "priors.d0": 4.0}),
            c("structure-prm lam 1 d0 4", "structure-prm", {"priors.lam": 1.0,
                                                            "priors.d0": 4.0}),
            *[c(f"{a} lam {lam}", a, {"priors.lam": lam})
              for a in ("cum-structure-inspection", "mission-static", "mira-prm")
              for lam in (0.25, 1.0)],
        ]),
        ("geometry prior, Exp.6 leave-one-out (candidates)", E6L, [], [
            c(f"{a} lam {lam}", a, {"priors.lam": lam})
            for a in ("mira-prm", "loo-structure", "loo-mission-flow", "loo-inspection",
                      "loo-feedback") for lam in (0.25, 1.0)]),
        ("geometry prior, Exp.3 ceiling 40 (candidates)", E3, [], [
            c(f"{a} lam {lam}", a, {"priors.lam": lam})
            for a in ("structure-prm", "mission-static", "mira-prm")
            for lam in (0.25, 0.7, 1.0)] + [
            c("structure-prm lam 0.25 d0 4", "structure-prm", {"priors.lam": 0.25,
                                                               "priors.d0": 4.0}),
            c("structure-prm lam 0.25 w_ref 24", "structure-prm", {"priors.lam": 0.25,
                                                                   "priors.w_ref": 24.0}),
            c("structure-prm eps 1 (uniform nodes, adaptive k)", "structure-prm",
              {"priors.eps": 1.0})]),
        ("geometry prior, Exp.2 (candidates)", E2, [], [
            c(f"{a} lam {lam}", a, {"priors.lam": lam})
            for a in ("mission-only", "mira-prm") for lam in (0.25, 1.0)]),
        ("geometry prior, Exp.9 core (candidates)", E9, [], [
            c(f"mira-prm lam {lam}", "mira-prm", {"priors.lam": lam}) for lam in (0.25, 1.0)]),
    ],
    "F4": [
        ("mission flow, Exp.3 ceiling 40", E3, [], [
            c("mission-static", "mission-static", NEW_G),
            *[c(f"mission-static sigma_m {s}", "mission-static", o(NEW_G, priors__sigma_m=s))
              for s in (1.0, 4.0)],
            c("mission-static coarse factor 4", "mission-static", o(NEW_G, coarse_factor=4)),
            c("mission-static flow only (w 0/1/0, eps 0)", "mission-static",
              o(NEW_G, priors__weights=[0, 1, 0], priors__eps=0.0)),
            c("mission-static inspection only (w 0/0/1)", "mission-static",
              o(NEW_G, priors__weights=[0, 0, 1]))]),
        ("mission flow, Exp.2", E2, [], [
            c("mission-only", "mission-only", NEW_G),
            *[c(f"mission-only sigma_m {s}", "mission-only", o(NEW_G, priors__sigma_m=s))
              for s in (1.0, 4.0)],
            c("mission-only flow only (w 0/1/0)", "mission-only",
              o(NEW_G, priors__weights=[0, 1, 0]))]),
    ],
    "F5": [
        ("uniform floor, Exp.3 ceiling 40", E3, [], [
            c(f"mission-static eps {e}", "mission-static", o(NEW_G, priors__eps=e))
            for e in (0.0, 0.15, 0.35, 1.0)]),
        ("uniform floor, Exp.6 cumulative", E6C, [], [
            c(f"mission-static eps {e}", "mission-static", o(NEW_G, priors__eps=e))
            for e in (0.0, 0.15, 0.35, 1.0)]),
    ],
    "F6": [
        (f"collision model {model}, Exp.3 ceiling 40", E3, ["--collision", model], [
            c(a, a, dict(NEW_G) if a != "prm" and a != "prm-star" else None)
            for a in ("prm", "prm-star", "mission-static", "structure-prm", "mira-prm")]
         + [c("structure-prm accepted", "structure-prm", o(NEW_G, ACC))])
        for model in ("closed", "open")
    ] + [
        (f"collision model {model}, Exp.6 cumulative", E6C, ["--collision", model], [
            c("uniform-prm", "uniform-prm"), c("structure-prm", "structure-prm", NEW_G),
            c("structure-prm lam 0.25", "structure-prm", OLD_G)])
        for model in ("closed", "open")
    ] + [
        (f"collision model {model}, Exp.2", E2, ["--collision", model], [
            c("prm", "prm"), c("mission-only", "mission-only", NEW_G)])
        for model in ("closed", "open")
    ],
    "F7": [
        ("k0 of the development profile (unstated), Exp.3 ceiling 40", E3, [], [
            c(f"{a} k0 {k}", a, o(NEW_G, k0=k)) for a in ("mission-static", "structure-prm")
            for k in (5, 8, 10)]),
        ("k0 of the development profile (unstated), Exp.2", E2, [], [
            c(f"mission-only k0 {k}", "mission-only", o(NEW_G, k0=k)) for k in (5, 8, 10)]),
        ("k0 of the development profile (unstated), Exp.6 cumulative", E6C, [], [
            c(f"uniform-prm k0 {k}", "uniform-prm", {"k0": k}) for k in (5, 10)]),
    ],
}


def ensure_manifest(exp: str, mdir: Path) -> None:
    if not (mdir / exp / "manifest.yaml").exists():
        subprocess.run([str(ROOT / ".venv/bin/mira"), "freeze", exp, "--manifests-dir",
                        str(mdir)], check=True, cwd=ROOT, capture_output=True)


def run_block(title, where, flags, configs, seeds, mdir) -> list[dict]:
    exp, cond = where
    ensure_manifest(exp, mdir)
    with tempfile.NamedTemporaryFile(suffix=".json") as tmp:
        cmd = [PY, str(HERE / "_harness.py"), exp, *configs, "--seeds",
               str(min(seeds, 3) if exp == "exp9" else seeds), "--manifests-dir", str(mdir),
               "--json", tmp.name, *flags]
        if cond:
            cmd += ["--condition", cond]
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        rows = json.loads(Path(tmp.name).read_text())["rows"]
    print(f"\n#### {title}\n")
    print("| configuration | runs | success % | robust % | time ms | checks | edges | added |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['label']} | {r['runs']} | {r['success']:.1f} | {r['robust']:.1f} | "
              f"{r['time_ms']:.2f} | {r['checks']:.0f} | {r['edges']:.0f} | {r['added']:.1f} |")
    sys.stdout.flush()
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pilots", nargs="*", default=list(PILOTS))
    ap.add_argument("--seeds", type=int, default=6, help="seeds per mission (Exp.9: at most 3)")
    ap.add_argument("--manifests-dir", default="/tmp/fid-manifests")
    ap.add_argument("--json", default=None, help="also write every table's rows here")
    args = ap.parse_args()
    mdir = Path(args.manifests_dir)
    out = {}
    for name in args.pilots:
        print(f"\n### {name}")
        out[name] = [dict(title=t, rows=run_block(t, w, f, cs, args.seeds, mdir))
                     for t, w, f, cs in PILOTS[name]]
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
