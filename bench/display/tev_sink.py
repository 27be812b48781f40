#!/usr/bin/env python3
"""A stand-in for the tev viewer for benchmarks: accepts connections on 127.0.0.1:PORT, reads whole
tev packets (uint32 length first, then the type byte) and counts them, as fast as tev's socket
reader would, without drawing anything. Prints one summary line when stopped (SIGTERM/SIGINT).

    tev_sink.py PORT
"""
import resource
import selectors
import signal
import socket
import sys


def main():
    port = int(sys.argv[1])
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", port))
    server.listen(8)
    server.setblocking(False)
    sel = selectors.DefaultSelector()
    sel.register(server, selectors.EVENT_READ)
    buffers = {}
    counts = {"connections": 0, "packets": 0, "bytes": 0, "create": 0, "update": 0}
    running = [True]

    def stop(*_):
        running[0] = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print("listening", flush=True)
    while running[0]:
        for key, _ in sel.select(timeout=0.1):
            if key.fileobj is server:
                conn, _ = server.accept()
                conn.setblocking(False)
                sel.register(conn, selectors.EVENT_READ)
                buffers[conn] = bytearray()
                counts["connections"] += 1
                continue
            conn = key.fileobj
            try:
                data = conn.recv(1 << 20)
            except BlockingIOError:
                continue
            if not data:
                sel.unregister(conn)
                conn.close()
                del buffers[conn]
                continue
            buf = buffers[conn]
            buf += data
            counts["bytes"] += len(data)
            while len(buf) >= 5:
                length = int.from_bytes(buf[0:4], "little")
                if len(buf) < length:
                    break
                kind = buf[4]
                counts["packets"] += 1
                counts["create"] += kind == 4
                counts["update"] += kind == 6
                del buf[:length]
    usage = resource.getrusage(resource.RUSAGE_SELF)
    counts["cpu_s"] = round(usage.ru_utime + usage.ru_stime, 3)  # the viewer's own cost
    print(" ".join(f"{k}={v}" for k, v in counts.items()), flush=True)


if __name__ == "__main__":
    main()
