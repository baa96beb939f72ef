"""MuJoCo's C functions callable from numba: the ``libmujoco`` the ``mujoco`` package loaded, by symbol name.

Compiled loops call these on the addresses of MjModel / MjData (``_address``) and of their arrays
(``ndarray.ctypes.data``), so what they compute is MuJoCo's own, bit for bit, and a loop over many worlds runs
without the GIL and without the bindings' per-call conversion. Used by the batched LIDAR
(``sensing/native_rays.py``: the casts, and the kinematics that pose each world's rover channel) and the batched
guidance step (``envs/mujoco/native_steps.py``: physics steps and the rover pairs that touched).
"""

from __future__ import annotations

import glob
import os

from mjswarm.gl import select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

import llvmlite.binding as llvm  # noqa: E402
import mujoco  # noqa: E402
from numba import types  # noqa: E402
from numba.extending import intrinsic  # noqa: E402

_LIBRARY = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*")))
if not _LIBRARY:
    raise ImportError(f"no libmujoco next to the mujoco package ({os.path.dirname(mujoco.__file__)})")
llvm.load_library_permanently(_LIBRARY[0])  # the file the bindings loaded: LLVM resolves the symbols by name

F64P, I32P, U8P = types.CPointer(types.float64), types.CPointer(types.int32), types.CPointer(types.uint8)

mj_multi_ray = types.ExternalFunction(
    "mj_multiRay",
    # (m, d, pnt[3], vec, geomgroup, flg_static, bodyexclude, geomid, dist, normal (NULL), nray, cutoff)
    types.void(types.intp, types.intp, F64P, F64P, U8P, types.uint8, types.int32, I32P, F64P, types.intp,
               types.int32, types.float64),
)
mj_step = types.ExternalFunction("mj_step", types.void(types.intp, types.intp))
mj_kinematics = types.ExternalFunction("mj_kinematics", types.void(types.intp, types.intp))
mj_get_state = types.ExternalFunction("mj_getState", types.void(types.intp, types.intp, F64P, types.uint32))
"""(m, d, state, spec): ``mj_getState``."""
mj_set_state = types.ExternalFunction("mj_setState", types.void(types.intp, types.intp, F64P, types.uint32))
"""(m, d, state, spec): ``mj_setState``."""
mj_geom_distance = types.ExternalFunction(
    "mj_geomDistance", types.float64(types.intp, types.intp, types.int32, types.int32, types.float64, types.intp))
"""(m, d, geom1, geom2, distmax, fromto (0: NULL)): ``mj_geomDistance``."""

NWARNING = int(mujoco.mjtWarning.mjNWARNING)
"""Entries of ``mjData.warning``: mjWarningStat {int lastinfo; int number} each."""


@intrinsic
def f64_at(typingctx, address):
    """The float64 pointer at an integer address (``numba.carray(f64_at(a), shape)`` views it)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(F64P))

    return F64P(types.intp), codegen


@intrinsic
def i32_at(typingctx, address):
    """The int32 pointer at an integer address."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(I32P))

    return I32P(types.intp), codegen
