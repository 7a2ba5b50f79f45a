"""meshcat's server, bound to the loopback interface only.

meshcat's ``ZMQWebSocketBridge`` calls tornado's ``Application.listen`` without an address,
so its web server listens on every interface (STACK_NOTES: 0.0.0.0:7000 and [::]:7000) — on
a cane user's laptop in a café, anyone on the Wi-Fi could watch. This launcher pins that
call to 127.0.0.1 and then runs meshcat's own server main (ZeroMQ is already on 127.0.0.1).

    python -m seatcane.viewer_server [--zmq-url tcp://127.0.0.1:PORT]
"""

from __future__ import annotations

from typing import Any

LOOPBACK = "127.0.0.1"


def main() -> None:
    import tornado.web
    from meshcat.servers import zmqserver

    listen = tornado.web.Application.listen

    def loopback_listen(self: tornado.web.Application, port: int, address: str = "",
                        **kwargs: Any) -> Any:
        del address
        return listen(self, port, address=LOOPBACK, **kwargs)

    tornado.web.Application.listen = loopback_listen  # type: ignore[method-assign, assignment]
    zmqserver.main()


if __name__ == "__main__":
    main()
