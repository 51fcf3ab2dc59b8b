"""``ros.middleware.participant_threads``: the threads of a live Fast DDS participant (the profiles file:
``test/ros/test_package_layout.py``)."""

from __future__ import annotations

from pathlib import Path

from hadamard_contact_ros.ros.middleware import participant_threads


def _tasks(root: Path, names: list[str]) -> Path:
    for i, name in enumerate(names):
        (root / str(100 + i)).mkdir()
        (root / str(100 + i) / 'comm').write_text(name + '\n')
    return root


def test_participant_threads_are_the_event_threads(tmp_path):
    tasks = _tasks(tmp_path, ['python', 'dds.ev.0', 'dds.shm.wdog', 'dds.udp.7000', 'dds.ev.1'])
    assert participant_threads(tasks) == ['dds.ev.0', 'dds.ev.1']


def test_no_participant_after_shutdown_and_no_proc_is_none(tmp_path):
    assert participant_threads(_tasks(tmp_path, ['python', 'dds.shm.wdog'])) == []
    assert participant_threads(tmp_path / 'missing') == []

