"""The no_network fixture itself: a connection attempt under it raises and is recorded."""

import socket

import pytest


def test_the_offline_guard_stops_connections(no_network: list[object]) -> None:
    with pytest.raises(OSError, match="offline"):
        socket.create_connection(("127.0.0.1", 9))
    s = socket.socket()
    with pytest.raises(OSError, match="offline"):
        s.connect(("127.0.0.1", 9))
    s.close()
    assert len(no_network) == 2
