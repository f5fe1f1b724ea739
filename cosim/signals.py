"""SIGINT and SIGTERM: held back from a stretch of code and delivered right after it, or turned into
:class:`Stopped` so that a long job stops cleanly."""
import contextlib
import os
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def held():
    """Hold SIGINT and SIGTERM for the duration; deliver the first one caught, to the handler there was, after.

    Python runs signal handlers in the main thread, whichever thread the signal reached,
    between two bytecodes: a handler that raises (KeyboardInterrupt, say) can interrupt
    anything.  Here the handlers only note the signal.  In any other thread than the main
    one (where handlers cannot be changed, and do not run) this does nothing.  Nests.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {number: signal.getsignal(number) for number in SIGNALS}
    try:
        for number in SIGNALS:
            signal.signal(number, lambda signum, frame: caught.append(signum))
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        if caught:
            signal.raise_signal(caught[0])


class Stopped(BaseException):
    """SIGTERM (or SIGINT) received: stop the command, cleanly.

    A BaseException, as KeyboardInterrupt: the ``except Exception`` of the libraries it
    passes through (dask's, for one) must not take it for an error and go on.
    """

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM raise :class:`Stopped` (cleanup runs); a second one exits at once."""
    received = []

    def stop(signum, frame):
        if received:
            os._exit(128 + signum)
        received.append(signum)
        raise Stopped(signum)

    previous = {number: signal.signal(number, stop) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
