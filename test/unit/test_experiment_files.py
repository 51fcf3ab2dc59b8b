"""``write_atomic``: a reader polling a file that the runner rewrites (``logs/pids.json``) sees a whole
version, never a part."""

from __future__ import annotations

import threading

from hadamard_contact_ros.files import write_atomic


def test_a_concurrent_reader_sees_only_whole_versions(tmp_path):
    path = tmp_path / 'pids.json'
    versions = ['{"a": 1}\n' * 20000, '{"b": 22}\n' * 30000]
    write_atomic(path, versions[0])
    seen: set[str] = set()
    stop = threading.Event()

    def read() -> None:
        while not stop.is_set():
            seen.add(path.read_text())

    reader = threading.Thread(target=read)
    reader.start()
    try:
        for i in range(400):
            write_atomic(path, versions[i % 2])
    finally:
        stop.set()
        reader.join()
    assert seen <= set(versions), sorted(len(s) for s in seen - set(versions))
    assert [p.name for p in tmp_path.iterdir()] == ['pids.json']  # no temporary left behind
