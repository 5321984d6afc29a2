"""Builds slung's compiled kernel; everything else is in pyproject.toml.

The extension is optional: without a C compiler slung installs and runs its pure-Python kernel,
which gives the same numbers, only slower (`slung --version` says which one runs).
"""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

# Same IEEE arithmetic as Python: no fused multiply-add (contraction), no fast-math. MSVC's
# /fp:precise does not contract since Visual Studio 2022 (17.0); GCC and Clang need the flag.
FLAGS = {"msvc": ["/O2", "/fp:precise"]}
GCC_FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]


class BuildExt(build_ext):
    """Compiler flags chosen for the compiler that builds (GCC's flags break MSVC)."""

    def build_extensions(self) -> None:
        flags = FLAGS.get(self.compiler.compiler_type, GCC_FLAGS)
        for ext in self.extensions:
            ext.extra_compile_args = list(flags)
        super().build_extensions()


setup(
    ext_modules=[
        Extension(
            "slungcli._ckernel",
            sources=["slungcli/sim/_ckernel.c"],
            depends=["slungcli/slung_api.h", "slungcli/sim/_crotors.h",
                     "slungcli/sim/_cwind.h", "slungcli/sim/_cwinch.h", "slungcli/sim/_cflight.h"],
            optional=True,
        )
    ],
    cmdclass={"build_ext": BuildExt},
)
