"""Small pytree dataclass helpers (no flax dependency).

``pytree_dataclass`` makes a frozen dataclass whose fields are all pytree
leaves (traced arrays), updated with ``.replace(**changes)`` like
``flax.struct.dataclass``.
"""

from __future__ import annotations

import dataclasses
from typing import TypeVar

import jax

T = TypeVar("T")


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Frozen dataclass registered as a pytree whose fields are all data."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    jax.tree_util.register_dataclass(cls, data_fields=names, meta_fields=[])

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    cls.replace = replace
    return cls


def stack_trees(trees):
    """Stack a sequence of same-shaped pytrees along a new leading axis."""
    return jax.tree_util.tree_map(lambda *x: jax.numpy.stack(x), *trees)


def concat_trees(trees):
    """Concatenate a sequence of pytrees along their leading axis."""
    return jax.tree_util.tree_map(lambda *x: jax.numpy.concatenate(x), *trees)
