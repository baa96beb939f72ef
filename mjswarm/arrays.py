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
    ``accumulate``): a scatter the rules need, which the array API standard does not have. ``target`` is
    1-D; nothing here waits on a device (no mask selection, no data-dependent shapes)."""
    if isinstance(target, np.ndarray):
        np.add.at(target, index, values)
    else:
        target.index_put_((index,), values, accumulate=True)


def min_at(target: Any, index: Any, values: Any) -> None:
    """``target[index] = min(target[index], values)`` with repeated indices taking the least (``np.minimum.at``;
    torch's ``scatter_reduce_`` with ``amin``): a winner per slot without sorting. ``target`` is 1-D."""
    if isinstance(target, np.ndarray):
        np.minimum.at(target, index, values)
    else:
        target.scatter_reduce_(0, index, values, reduce="amin")


def zeros(shape: tuple[int, ...], dtype: Any, device: Any = None) -> Any:
    """Zeros of a NumPy ``dtype``: a NumPy array (``device`` None) or a torch tensor of that dtype on ``device``."""
    if device is None:
        return np.zeros(shape, dtype=dtype)
    import torch

    return torch.zeros(shape, dtype=torch.from_numpy(np.zeros(0, dtype=dtype)).dtype, device=device)


def on(value: Any, device: Any = None) -> Any:
    """A host array (NumPy, or anything ``np.asarray`` takes) as the library of ``device``: itself for None, else a
    torch tensor there."""
    if device is None:
        return value
    import torch

    return torch.as_tensor(np.asarray(value), device=device)


def to_host(value: Any) -> np.ndarray:
    """Any array as a NumPy array (a copy off a device; NumPy arrays as they are)."""
    if isinstance(value, np.ndarray):
        return value
    return value.detach().cpu().numpy()


def copy(value: Any) -> Any:
    """An independent copy, in the array's own library."""
    return value.copy() if isinstance(value, np.ndarray) else value.clone()


def saved(value: Any) -> Any:
    """A checkpoint's copy of an array: a CPU torch tensor (``torch.load(..., weights_only=True)`` reads it)."""
    import torch

    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value).copy())
    return value.detach().cpu().clone()


def restored(value: Any, device: Any = None) -> Any:
    """A checkpoint's tensor back in the library of ``device``: a NumPy array (None) or a tensor on ``device``."""
    return value.numpy().copy() if device is None else value.to(device).clone()
