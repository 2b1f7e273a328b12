"""asyncio's report of an abandoned gather's AllExit is dropped, and nothing else is."""

import logging
import sys

from distributed.client import AllExit

from granflow_cli.sweep.executors import AbandonedGathers


def _record(error):
    try:
        raise error
    except type(error):
        info = sys.exc_info()
    return logging.LogRecord("asyncio", logging.ERROR, __file__, 1,
                             "Task exception was never retrieved", None, info)


def test_only_allexit_is_dropped():
    keep = AbandonedGathers()
    assert not keep.filter(_record(AllExit()))
    assert keep.filter(_record(RuntimeError("a real failure")))
    assert keep.filter(logging.LogRecord("asyncio", logging.ERROR, __file__, 1, "text",
                                         None, None))
