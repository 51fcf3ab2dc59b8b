"""The bilateral report: a figure's title names what the run changed from the default experiment."""

from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG, load_config
from hadamard_contact_ros.bilateral.report import settings_text


def test_the_default_experiment_has_no_settings_in_its_title():
    for controller in ('modal', 'position_symmetric'):
        assert settings_text(load_config(DEFAULT_CONFIG, {'bilateral_controller': {'controller': controller}})) == ''


def test_a_delayed_lossy_run_is_named_so():
    cfg = load_config(DEFAULT_CONFIG, {'bilateral_controller': {'channel_delay_steps': 10, 'channel_loss': 0.01}})
    assert settings_text(cfg) == 'bilateral_controller.channel_delay_steps=10, bilateral_controller.channel_loss=0.01'
    many = load_config(DEFAULT_CONFIG, {'operator': {'stiffness': 100.0, 'damping': 5.0, 'amplitude': 0.02},
                                        'environment': {'stiffness': 8000.0, 'damping': 50.0, 'position': 0.01,
                                                        'enabled': False}})
    text = settings_text(many, most=3)
    assert text.count('=') == 3 and text.endswith(', ...'), text
