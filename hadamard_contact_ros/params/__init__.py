"""Parameter specifications: one declaration serves ROS descriptors, YAML files and offline runs."""

from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import describe, from_mapping, param, specs, to_mapping, validate

__all__ = ['ParameterError', 'describe', 'from_mapping', 'param', 'specs', 'to_mapping', 'validate']
