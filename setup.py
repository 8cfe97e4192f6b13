"""Build the compiled planner core and bundle the Hydra configs; everything else is in pyproject.toml."""

import shutil
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

extra_compile_args = [] if sys.platform == "win32" else ["-O3", "-std=c99", "-pthread"]
extra_link_args = [] if sys.platform == "win32" else ["-pthread"]


class BuildPyWithConfigs(build_py):
    """Copy the repository's conf/ into the built package as learch_torch/conf, so that an installed (not
    editable) package finds its Hydra configs; a source checkout uses conf/ itself."""

    def run(self) -> None:
        super().run()
        src = Path(__file__).parent / "conf"
        if src.is_dir() and not self.editable_mode:
            dst = Path(self.build_lib) / "learch_torch" / "conf"
            shutil.rmtree(dst, ignore_errors=True)
            shutil.copytree(src, dst)


setup(
    cmdclass={"build_py": BuildPyWithConfigs},
    ext_modules=[
        Extension(
            "learch_torch.planning._core",
            sources=["learch_torch/planning/_core.c"],
            depends=["learch_torch/planning/_search_grid.h"],
            extra_compile_args=extra_compile_args,
            extra_link_args=extra_link_args,
        )
    ],
)
