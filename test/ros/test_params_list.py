"""String-list parameters (``tuple`` kind): offline specs and ROS declaration."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import from_mapping, param, specs


@dataclass(frozen=True)
class P:
    topics: tuple = param((), 'topics')
    more: tuple = param(('/x',), 'with a default')


def test_spec_list_kind() -> None:
    assert from_mapping(P, {'topics': ['/a', '/b']}).topics == ('/a', '/b')
    assert from_mapping(P, {}).more == ('/x',)
    s = specs(P)[0]
    assert s.kind is tuple and 'list of strings' in s.range_text()
    for bad in ('/a', ['/a', 3], 7):
        with pytest.raises(ParameterError, match='topics'):
            from_mapping(P, {'topics': bad})


@pytest.mark.parametrize('args,expected', [([], ((), ('/x',))),
                                           (['-p', 'topics:=[/a, /b]', '-p', 'more:=[]'], (('/a', '/b'), ()))])
def test_declared_as_string_array(args: list[str], expected: tuple, domain: int) -> None:
    rclpy = pytest.importorskip('rclpy')
    from hadamard_contact_ros.ros.params import DeclaredParams
    ctx = rclpy.Context()
    rclpy.init(args=['x', '--ros-args', *args], context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('p', context=ctx)
        v = DeclaredParams(node, P).value
        assert (v.topics, v.more) == expected
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_wrong_type_names_the_parameter(domain: int) -> None:
    rclpy = pytest.importorskip('rclpy')
    from hadamard_contact_ros.ros.params import DeclaredParams
    ctx = rclpy.Context()
    rclpy.init(args=['x', '--ros-args', '-p', 'topics:=/a'], context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('p', context=ctx)
        with pytest.raises(ParameterError, match=r"topics: wrong type.*list"):
            DeclaredParams(node, P)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
