"""The array library of the task rules' inputs: NumPy's own namespace for NumPy arrays, the Python array API
(``array_api_compat``) for anything else (torch tensors on the CPU or a GPU).

The rules every backend shares (target collection, Eq. 7, rover contacts, the LIDAR encoding) are written once
against this namespace, so the NumPy core and a device-resident one (MuJoCo Warp's worlds as torch tensors)
run the same code; NumPy >= 2 implements the standard in its main namespace, so NumPy inputs pay nothing for it.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np


def namespace(*arrays: Any) -> ModuleType:
    """The array API namespace of ``arrays`` (``numpy`` itself when every one is a NumPy array or scalar)."""
    if all(isinstance(a, np.ndarray | np.generic) for a in arrays):
        return np
    from array_api_compat import array_namespace

    return array_namespace(*arrays)


def add_at(target: Any, index: Any, values: Any) -> None:
    """``target[index] += values`` with repeated indices accumulating (``np.add.at``; torch's ``index_put_`` with
    ``accumulate``): the one scatter the rules need, which the array API standard does not have. ``target`` is
    1-D; nothing here waits on a device (no mask selection, no data-dependent shapes)."""
    if isinstance(target, np.ndarray):
        np.add.at(target, index, values)
    else:
        target.index_put_((index,), values, accumulate=True)
