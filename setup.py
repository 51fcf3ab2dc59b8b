"""ament_python package: ``colcon build`` installs the executables to lib/hadamard_contact_ros (setup.cfg);
``pip install .`` puts the same console scripts on the venv's PATH."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'hadamard_contact_ros'

# Executables: name -> module:function. Nodes first, then offline tools.
EXECUTABLES = {
    'master_plant': 'hadamard_contact_ros.sim_nodes.plant_node:main_master',
    'slave_plant': 'hadamard_contact_ros.sim_nodes.plant_node:main_slave',
    'operator': 'hadamard_contact_ros.sim_nodes.operator_node:main',
    'environment': 'hadamard_contact_ros.sim_nodes.environment_node:main',
    'bilateral_controller': 'hadamard_contact_ros.nodes.bilateral_controller:main',
    'bilateral_graph': 'hadamard_contact_ros.nodes.compose:main_bilateral',
    'paddle_foot_plant': 'hadamard_contact_ros.sim_nodes.paddle_foot_plant:main',
    'icem_controller': 'hadamard_contact_ros.nodes.icem_controller:main',
    'paddle_foot_graph': 'hadamard_contact_ros.nodes.compose:main_paddle_foot',
    'compose': 'hadamard_contact_ros.nodes.compose:main',
    'simulate': 'hadamard_contact_ros.cli.simulate:main',
    'analyze': 'hadamard_contact_ros.cli.analyze:main',
    'paddle_foot_simulate': 'hadamard_contact_ros.cli.simulate:main_paddle_foot',
    'bag_recorder': 'hadamard_contact_ros.bag.recorder_node:main',
    'bag_player': 'hadamard_contact_ros.bag.player_node:main',
}

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench', 'bench.*']),
    package_data={'hadamard_contact_ros.ros': ['fastdds_profiles.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'rosbags>=0.10', 'mcap>=1.1', 'matplotlib', 'pyyaml'],
    zip_safe=True,
    maintainer='hadamard_contact_ros maintainers',
    maintainer_email='maintainers@hadamard-contact-ros.invalid',
    description='Modal bilateral teleoperation and the ICEM paddle foot (Hadamard modes) as a ROS 2 graph.',
    license='Apache-2.0',
    entry_points={'console_scripts': [f'{k} = {v}' for k, v in EXECUTABLES.items()]},
)
