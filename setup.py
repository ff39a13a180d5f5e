"""ament_python package dmp_otsa_ros; also installable with pip."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'dmp_otsa_ros'

# Console scripts of docs/interface.md, each added once it works.
CONSOLE_SCRIPTS = [
    'planner_node = dmp_otsa_ros.nodes.planner_node:main',
    'goal_tracker_node = dmp_otsa_ros.nodes.goal_tracker_node:main',
    'mavlink_bridge_node = dmp_otsa_ros.nodes.mavlink_bridge_node:main',
    'dynamics_node = dmp_otsa_ros.nodes.dynamics_node:main',
    'companion = dmp_otsa_ros.nodes.companion:main',
    'landing_sim = dmp_otsa_ros.cli.landing_sim:main',
    'reproduce_paper = dmp_otsa_ros.cli.reproduce_paper:main',
    'flight_recorder = dmp_otsa_ros.ros.recorder:main',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ],
    package_data={PACKAGE: []},
    python_requires='>=3.10',
    install_requires=['numpy', 'pyyaml', 'filterpy', 'pymavlink', 'pyserial', 'matplotlib',
                      'mcap', 'mcap-ros2-support'],
    extras_require={
        # The ROS 2 Jazzy wheels from PyPI, for a machine without a ROS install.
        'ros': ['ros-jazzy-rclpy', 'ros-jazzy-common-interfaces',
                'ros-jazzy-rmw-fastrtps-cpp'],
        # flake8 and pydocstyle: test/test_flake8.py and test/test_pep257.py.
        'test': ['pytest', 'hypothesis', 'flake8', 'pydocstyle'],
    },
    zip_safe=True,
    maintainer='dmp_otsa_ros maintainers',
    maintainer_email='maintainers@users.noreply.dmpotsaros.example',
    description='Precision quadrotor landing with DMP-OTSA on ROS 2 Jazzy',
    license='BSD-3-Clause',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
