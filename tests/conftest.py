import os

os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_collection_modifyitems(config, items):
    """The files that hold a test marked ``slow`` run first; every file's tests keep their order.

    ``make test`` gives each file to one of two workers (``--dist loadfile --no-loadscope-reorder``),
    in this order: the long files start at once and the short ones fill both workers at the end.
    pytest-xdist's own order (most tests first) left the demo's one 3-minute test for last, with
    the other worker idle beside it."""
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)
