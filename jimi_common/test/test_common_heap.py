"""heap.settle: start-up objects leave the collector's passes; cycles made later still go."""

import gc
import weakref

import pytest

from jimi_common import heap


class Node:
    """An object that can be part of a reference cycle."""

    def __init__(self) -> None:
        self.other: object = None


@pytest.fixture(autouse=True)
def _unfreeze():
    yield
    gc.unfreeze()  # the other tests of this process see an ordinary heap


def test_settle_freezes_what_start_up_made():
    model = [Node() for _ in range(1000)]  # a node's models, built before it spins
    frozen = heap.settle()
    assert frozen >= len(model)
    tracked = {id(o) for o in gc.get_objects()}  # what a full collection walks
    assert not any(id(n) in tracked for n in model)


def test_cycles_made_after_settle_are_still_collected():
    heap.settle()
    a, b = Node(), Node()
    a.other, b.other = b, a
    gone = weakref.ref(a)
    del a, b
    gc.collect()
    assert gone() is None


def test_start_up_garbage_is_collected_before_the_freeze():
    a, b = Node(), Node()
    a.other, b.other = b, a
    gone = weakref.ref(a)
    del a, b
    heap.settle()
    assert gone() is None  # freed, not frozen for the life of the process
