"""A serial port shared over the network, as ser2net shares one: an RFC 2217 server in the test's
process (pyserial's PortManager) that keeps the bytes its one client sent to the port."""

from __future__ import annotations

import socket
import threading

import serial
import serial.rfc2217


class RFC2217Server:
    def __init__(self) -> None:
        self.received = bytearray()
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.url = f"rfc2217://127.0.0.1:{self._listener.getsockname()[1]}"
        threading.Thread(target=self._serve, name="rfc2217-server", daemon=True).start()

    def _serve(self) -> None:
        connection, _ = self._listener.accept()
        port = serial.serial_for_url("loop://")  # the settings the client negotiates land here
        manager = serial.rfc2217.PortManager(port, _Sender(connection))
        while data := connection.recv(1024):
            self.received += b"".join(manager.filter(data))

    def close(self) -> None:
        self._listener.close()


class _Sender:
    """What PortManager writes its answers to: the client's socket."""

    def __init__(self, connection: socket.socket) -> None:
        self._connection = connection

    def write(self, data: bytes) -> None:
        self._connection.sendall(data)
