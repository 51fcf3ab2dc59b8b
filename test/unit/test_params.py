"""Parameter specs (params/spec.py), params files (params/yaml_file.py) and the bilateral config."""

import math
import textwrap

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.bilateral.config import (
    DEFAULT_CONFIG,
    NODES,
    check_consistent,
    load_config,
    parse_overrides,
    with_values,
)
from hadamard_contact_ros.bilateral.params import ControllerParams, OperatorParams, PlantParams, WallParams
from hadamard_contact_ros.lockstep.params import LoopParams, ResponderParams
from hadamard_contact_ros.params import ParameterError, describe, from_mapping, specs, to_mapping, validate
from hadamard_contact_ros.params.yaml_file import load_params_file, node_params

ALL = [PlantParams, ControllerParams, OperatorParams, WallParams, LoopParams, ResponderParams]
RANGED = [(cls, s) for cls in ALL for s in specs(cls) if s.kind in (float, int) and s.low is not None]


# --- specs -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize('cls', ALL)
def test_defaults_are_valid_and_round_trip(cls):
    obj = from_mapping(cls, {})
    assert validate(obj) is obj
    assert from_mapping(cls, to_mapping(obj)) == obj
    assert describe(cls).count('\n') == len(specs(cls)) + 1


def test_table_one_defaults():
    c, p, w, o = (from_mapping(k) for k in (ControllerParams, PlantParams, WallParams, OperatorParams))
    assert (p.mass, p.damping, p.ts) == (0.5, 0.1, 0.001)
    assert (c.kp, c.kv, c.observer_cutoff, c.virtual_mass, c.virtual_damping) == (900.0, 60.0, 600.0, 0.5, 0.1)
    assert (c.modal_nominal_mass, c.modal_nominal_damping, c.controller) == (1.0, 0.2, 'modal')
    assert (w.stiffness, w.damping, w.position) == (4000.0, 150.0, 0.02)
    assert (o.stiffness, o.damping, o.amplitude) == (300.0, 20.0, 0.04)


@pytest.mark.parametrize('cls,spec', RANGED, ids=[f'{c.__name__}.{s.name}' for c, s in RANGED])
def test_out_of_range_names_parameter_and_range(cls, spec):
    below = spec.low - max(1.0, abs(spec.low)) if spec.kind is float else spec.low - 1
    with pytest.raises(ParameterError) as e:
        from_mapping(cls, {spec.name: below})
    msg = str(e.value)
    assert spec.name in msg and 'range' in msg
    assert f'[{spec.low:g}, {spec.high:g}]' in msg
    if spec.high is not None:
        above = spec.high * 2 + 1 if spec.kind is float else spec.high + 1
        with pytest.raises(ParameterError, match=spec.name):
            from_mapping(cls, {spec.name: above})


@settings(deadline=None, max_examples=200)
@given(data=st.data())
def test_values_inside_the_range_are_accepted(data):
    cls, spec = data.draw(st.sampled_from([(c, s) for c, s in RANGED if s.high is not None]))
    if spec.kind is float:
        v = data.draw(st.floats(spec.low, spec.high, allow_nan=False))
    else:
        v = data.draw(st.integers(int(spec.low), int(spec.high)))
    try:
        obj = from_mapping(cls, {spec.name: v})
    except ParameterError as e:  # only a cross-field rule may refuse a value in range
        assert 'must' in str(e) or 'outside' in str(e), str(e)
        return
    assert getattr(obj, spec.name) == v and type(getattr(obj, spec.name)) is spec.kind


@pytest.mark.parametrize('name,value', [
    ('kp', 'fast'), ('kp', True), ('kp', None), ('kp', [1.0]), ('controller', 3), ('controller', 'bogus'),
    ('force_sensing', 'RFOB'),
])
def test_wrong_types_on_controller(name, value):
    with pytest.raises(ParameterError) as e:
        from_mapping(ControllerParams, {name: value})
    assert str(e.value).startswith(f'{name}=')


def test_choices_are_listed_in_the_error():
    with pytest.raises(ParameterError, match="one of 'modal', 'position_symmetric', 'position_symmetric_dob'"):
        from_mapping(ControllerParams, {'controller': 'pid'})


@pytest.mark.parametrize('cls,name,value', [
    (PlantParams, 'substeps', 2.5), (PlantParams, 'substeps', True), (PlantParams, 'substeps', '10'),
    (WallParams, 'enabled', 1), (WallParams, 'enabled', 'true'), (PlantParams, 'integrator', 'euler'),
])
def test_wrong_types_int_bool_str(cls, name, value):
    with pytest.raises(ParameterError, match=name):
        from_mapping(cls, {name: value})


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf])
def test_non_finite_floats_are_refused(value):
    with pytest.raises(ParameterError, match=r'kv=.*not finite.*\[0, 100000\]'):
        from_mapping(ControllerParams, {'kv': value})


def test_int_for_float_is_coerced():
    c = from_mapping(ControllerParams, {'kp': 400})
    assert c.kp == 400.0 and type(c.kp) is float


def test_unknown_key_is_named():
    with pytest.raises(ParameterError, match='kpp: unknown parameter; known: .*kp'):
        from_mapping(ControllerParams, {'kpp': 1.0})
    assert from_mapping(ControllerParams, {'kpp': 1.0}, strict=False) == from_mapping(ControllerParams)
    assert from_mapping(ControllerParams, {'ctl.kp': 5.0, 'other': 1}, prefix='ctl.').kp == 5.0


@pytest.mark.parametrize('cls,values,match', [
    (PlantParams, {'position_min': 0.5, 'position_max': 0.5}, 'position_min'),
    (PlantParams, {'initial_position': 2.0}, 'initial_position'),
    (OperatorParams, {'return_start': 0.5}, 'return_start'),
])
def test_cross_field_rules(cls, values, match):
    with pytest.raises(ParameterError, match=match):
        from_mapping(cls, values)


# --- params files ----------------------------------------------------------------------------------------

def write(tmp_path, text, name='p.yaml'):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_default_config_is_the_default_experiment():
    cfg = load_config()
    assert cfg.steps == 3000 and cfg.master.ts == 0.001 and cfg.controller.controller == 'modal'
    assert load_params_file(DEFAULT_CONFIG)['**']['ts'] == 0.001
    assert node_params(DEFAULT_CONFIG, '/master_plant')['publish_clock'] is True


def test_load_config_with_set_overrides():
    overrides = parse_overrides(['bilateral_controller.kp=400', 'environment.enabled=false',
                                 '**.ts=0.002', 'operator.profile=sine', 'master_plant.substeps=20'])
    assert overrides['bilateral_controller'] == {'kp': 400} and overrides['**'] == {'ts': 0.002}
    cfg = load_config(overrides=overrides)
    assert cfg.controller.kp == 400.0 and type(cfg.controller.kp) is float
    assert cfg.wall.enabled is False and cfg.operator.profile == 'sine' and cfg.master.substeps == 20
    assert {p.ts for p in cfg.by_node().values()} == {0.002} and cfg.steps == 1500
    assert load_config().controller.kp == 900.0  # the file itself is untouched


@pytest.mark.parametrize('item', ['kp=1', 'bogus.kp=1', 'bilateral_controller.kp', '=1'])
def test_parse_overrides_rejects_malformed(item):
    with pytest.raises(ParameterError, match='NODE.PARAM=VALUE'):
        parse_overrides([item])


@pytest.mark.parametrize('item,match', [
    ('bilateral_controller.kp=abc', 'kp='), ('bilateral_controller.kp=-5', 'kp=-5: out of range'),
    ('environment.stiffnes=10', 'environment: unknown parameter.*stiffnes'),
    ('bilateral_controller.kv=.nan', 'kv=.*not finite'),
])
def test_bad_override_values_are_refused(item, match):
    with pytest.raises(ParameterError, match=match):
        load_config(overrides=parse_overrides([item]))


def test_section_without_ros_parameters_is_a_clear_error(tmp_path):
    path = write(tmp_path, """\
        /**:
          ros__parameters:
            ts: 0.001
        bilateral_controller:
          kp: 400.0
        """)
    with pytest.raises(ParameterError, match="section 'bilateral_controller' has no ros__parameters") as e:
        load_config(path)
    assert str(path) in str(e.value)


@pytest.mark.parametrize('text,match', [
    ('a: [1, 2\n', 'not valid YAML'),
    ('- 1\n- 2\n', 'expected a mapping of node names'),
    ('node: 3\n', 'has no ros__parameters'),
])
def test_malformed_params_files(tmp_path, text, match):
    with pytest.raises(ParameterError, match=match):
        load_params_file(write(tmp_path, text))


def test_missing_params_file(tmp_path):
    with pytest.raises(ParameterError, match='does not exist'):
        load_config(tmp_path / 'nope.yaml')


def test_params_file_format(tmp_path):
    path = write(tmp_path, """\
        /**:
          ros__parameters:
            ts: 0.002
            stiffness: 100.0
        /bilateral_controller:
          ros__parameters:
            kp: 100
            use_sim_time: true
            nested:
              deep: 1
        environment:
          ros__parameters:
        """)
    sections = load_params_file(path)
    assert sections['bilateral_controller'] == {'kp': 100, 'use_sim_time': True, 'nested.deep': 1}
    assert sections['environment'] == {}
    assert node_params(path, 'environment') == {'ts': 0.002, 'stiffness': 100.0}
    # /** values go to the nodes that declare them (stiffness: operator and environment, not the plants).
    path2 = write(tmp_path, """\
        /**:
          ros__parameters:
            ts: 0.002
            duration: 1.0
            stiffness: 100.0
        """, 'q.yaml')
    cfg = load_config(path2)
    assert cfg.operator.stiffness == 100.0 and cfg.wall.stiffness == 100.0 and cfg.steps == 500
    with pytest.raises(ParameterError, match='nested.deep'):  # dotted names are checked like any other
        load_config(path)


def test_unknown_parameter_in_a_node_section(tmp_path):
    path = write(tmp_path, """\
        operator:
          ros__parameters:
            amplitud: 0.02
        """)
    with pytest.raises(ParameterError, match='operator: unknown parameter.*amplitud'):
        load_config(path)


def test_check_consistent_catches_differing_ts_and_duration():
    cfg = load_config()
    check_consistent(cfg)
    bad = with_values(cfg, 'operator', ts=0.002)
    with pytest.raises(ParameterError, match='ts differs') as e:
        check_consistent(bad)
    assert "'operator': 0.002" in str(e.value)
    with pytest.raises(ParameterError, match='ts differs'):
        load_config(overrides=parse_overrides(['bilateral_controller.ts=0.0005']))
    with pytest.raises(ParameterError, match='duration differs'):
        check_consistent(with_values(cfg, 'slave_plant', duration=2.0))


def test_with_values_validates():
    cfg = load_config()
    assert with_values(cfg, 'bilateral_controller', kp=100).controller.kp == 100.0
    with pytest.raises(ParameterError, match='kp'):
        with_values(cfg, 'bilateral_controller', kp=-1.0)
    with pytest.raises(ParameterError, match='unknown'):
        with_values(cfg, 'environment', kp=1.0)
    assert set(cfg.by_node()) == set(NODES)


def test_a_section_for_no_node_is_refused(tmp_path):
    """A misspelt node name would reach no node (rcl hands each section to the node of that name), so the
    node meant would run on its defaults without a word."""
    path = write(tmp_path, """\
        master_plnt:
          ros__parameters:
            mass: 2.0
        bag_recorder:
          ros__parameters:
            storage: sqlite3
        """)
    with pytest.raises(ParameterError, match='master_plnt name no node .*master_plant'):
        load_config(path)
    path.write_text(path.read_text().replace('master_plnt', 'master_plant'))
    assert load_config(path).master.mass == 2.0  # the bag tools' sections are allowed beside the nodes'


def test_a_paddle_foot_section_for_no_node_is_refused(tmp_path):
    from hadamard_contact_ros.foot.config import load_config as load_foot
    path = write(tmp_path, """\
        icem_controler:
          ros__parameters:
            controller:
              kp: 3000.0
        """)
    with pytest.raises(ParameterError, match='icem_controler name no node .*icem_controller'):
        load_foot(path)
    path.write_text(path.read_text().replace('icem_controler', 'icem_controller'))
    assert load_foot(path).controller.kp == 3000.0
