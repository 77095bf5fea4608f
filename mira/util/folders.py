"""Where a study's files live by default, relative to the folder a command runs in: the
experiment definitions, their frozen manifests and the results (the `--*-dir` options)."""

from pathlib import Path

EXPERIMENTS_DIR = Path("experiments")
MANIFESTS_DIR = Path("manifests")
RESULTS_DIR = Path("results")
