"""Build the compiled planner core; everything else is declared in pyproject.toml."""

import sys

from setuptools import Extension, setup

extra_compile_args = [] if sys.platform == "win32" else ["-O3", "-std=c99", "-pthread"]
extra_link_args = [] if sys.platform == "win32" else ["-pthread"]

setup(
    ext_modules=[
        Extension(
            "learch_torch.planning._core",
            sources=["learch_torch/planning/_core.c"],
            depends=["learch_torch/planning/_search_grid.h"],
            extra_compile_args=extra_compile_args,
            extra_link_args=extra_link_args,
        )
    ]
)
