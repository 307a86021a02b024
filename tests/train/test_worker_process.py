"""The worker processes' request loop (train/worker_process.serve), run here on a socket pair."""

import socket
import threading
from multiprocessing.connection import Connection

from jaxlander.train.worker_process import NO_REPLY, serve


def _serving(handle):
    ours, theirs = socket.socketpair()
    conn = Connection(theirs.detach())
    errors = []

    def run():
        try:
            serve(conn, handle)
        except BaseException as exc:  # noqa: BLE001 - what the test asserts is absent
            errors.append(exc)

    thread = threading.Thread(target=run)
    thread.start()
    return Connection(ours.detach()), thread, errors


def test_requests_are_answered_in_order_and_close_ends_the_loop():
    parent, thread, errors = _serving(lambda kind, args: NO_REPLY if kind == "store" else args)
    parent.send(("echo", 1))
    parent.send(("store", 2))
    parent.send(("echo", 3))
    assert parent.recv() == ("ok", (1,)) and parent.recv() == ("ok", (3,))
    parent.send(("close",))
    thread.join(5)
    assert not thread.is_alive() and errors == []


def test_a_parent_gone_mid_run_ends_the_loop_quietly():
    replied = threading.Event()

    def handle(kind, args):
        replied.set()
        return "a reply nobody reads"

    parent, thread, errors = _serving(handle)
    parent.send(("work",))
    replied.wait(5)
    parent.send(("work",))
    parent.close()  # killed with a reply unread and a request in flight
    thread.join(5)
    assert not thread.is_alive() and errors == []
