"""Build hook: the repository's configs/ and aero_maps/ (one source, where the product keeps them)
and the CI example ship inside the wheel as ``ridecalc/examples``, for ``ridecalc examples DEST``.
Everything else is in pyproject.toml."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
EXAMPLE_DIRS = ("configs", "aero_maps")  # and examples/*, flattened: examples/ci -> ci


class BuildWithExamples(build_py):
    def run(self):
        super().run()
        target = Path(self.build_lib) / "ridecalc" / "examples"
        skip = shutil.ignore_patterns("__pycache__", "*.pyc")
        for name in EXAMPLE_DIRS:
            shutil.copytree(ROOT / name, target / name, dirs_exist_ok=True, ignore=skip)
        shutil.copytree(ROOT / "examples", target, dirs_exist_ok=True, ignore=skip)


setup(cmdclass={"build_py": BuildWithExamples})
