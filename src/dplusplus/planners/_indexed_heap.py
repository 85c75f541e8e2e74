"""The indexed binary heap of D* and D* Lite: it lives in :mod:`.kernel.queues`,
with the kernel's lazy-deletion heap; these names stay importable from here."""

from .kernel.queues import (KEY_TOL, IndexedHeap, heap_clear, heap_insert,  # noqa: F401
                            heap_remove, heap_update, key_less)
