"""Builds slung's compiled kernel; everything else is in pyproject.toml.

The extension is optional: without a C compiler slung installs and runs its pure-Python kernel,
which gives the same numbers, only slower.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "slungcli._ckernel",
            sources=["slungcli/_ckernel.c", "slungcli/_cjson.c", "slungcli/_ccrc.c"],
            # same IEEE arithmetic as Python: no fused multiply-add, no fast-math
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
