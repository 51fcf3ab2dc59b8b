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


def test_a_failed_write_names_the_file_and_leaves_no_temporary(tmp_path):
    """A failed ``write`` (a full disk) carries no file name of its own; the error names ``path``, so the
    runner's ``FAILED:`` line says which file it could not write."""
    import errno

    import pytest

    from hadamard_contact_ros.files import WriteError
    path = tmp_path / 'gone' / 'run.json'
    with pytest.raises(WriteError) as e:
        write_atomic(path, '{}\n')
    assert e.value.errno == errno.ENOENT and e.value.filename == str(path)
    assert str(e.value) == f'cannot write {path}: No such file or directory'
    assert isinstance(e.value, OSError)  # the experiments' one-line FAILED contract catches OSError
    assert list(tmp_path.iterdir()) == []
