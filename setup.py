"""Build the compiled planners (_core: A*/Dijkstra, _soft: MaxEnt) and the arm's clearance kernel
(chomp._clearance), and bundle the Hydra configs; the rest is in pyproject.toml."""

import shutil
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

extra_compile_args = [] if sys.platform == "win32" else ["-O3", "-std=c99", "-pthread"]
extra_link_args = [] if sys.platform == "win32" else ["-pthread"]


# Repository folders an installed (not editable) package needs, copied into it; a source checkout uses them
# where they are.
BUNDLED = {"conf": "conf", "data/urdf": "data/urdf", "data/pedestrian_example": "data/pedestrian_example"}


class BuildPyWithConfigs(build_py):
    """Copy the Hydra configs (conf/), the robot models (data/urdf/) and the pedestrian example the default
    ``task=pedestrian`` reads (data/pedestrian_example/) into the built package."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return
        for src_rel, dst_rel in BUNDLED.items():
            src = Path(__file__).parent / src_rel
            if src.is_dir():
                dst = Path(self.build_lib) / "learch_torch" / dst_rel
                shutil.rmtree(dst, ignore_errors=True)
                shutil.copytree(src, dst)


setup(
    cmdclass={"build_py": BuildPyWithConfigs},
    ext_modules=[
        Extension(
            "learch_torch.planning._core",
            sources=["learch_torch/planning/_core.c"],
            depends=[
                "learch_torch/planning/_search_grid.h",
                "learch_torch/planning/_heap.h",
                "learch_torch/planning/_batch.h",
            ],
            extra_compile_args=extra_compile_args,
            extra_link_args=extra_link_args,
        ),
        Extension(
            "learch_torch.planning._soft",
            sources=["learch_torch/planning/_soft.c"],
            depends=["learch_torch/planning/_heap.h", "learch_torch/planning/_batch.h"],
            # exp/log without errno (the kernels never read it): about a quarter faster soft backups
            extra_compile_args=extra_compile_args + ([] if sys.platform == "win32" else ["-fno-math-errno"]),
            extra_link_args=extra_link_args,
        ),
        Extension(
            "learch_torch.chomp._clearance",
            sources=["learch_torch/chomp/_clearance.c"],
            depends=["learch_torch/planning/_batch.h"],
            # sqrt and sin/cos without errno (the kernel never reads it), as _soft
            extra_compile_args=extra_compile_args + ([] if sys.platform == "win32" else ["-fno-math-errno"]),
            extra_link_args=extra_link_args,
        ),
    ],
)
