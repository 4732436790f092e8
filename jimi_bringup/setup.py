from glob import glob
from os.path import isfile

from setuptools import find_packages, setup

package_name = 'jimi_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', [f for f in glob('config/*') if isfile(f)]),
        (
            'share/' + package_name + '/config/record_profiles',
            glob('config/record_profiles/*.yaml'),
        ),
        (  # overrides:= files (values differ from the defaults on purpose)
            'share/' + package_name + '/config/overrides',
            glob('config/overrides/*.yaml'),
        ),
        ('share/' + package_name + '/launch', glob('launch/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='JIMI team',
    maintainer_email='jimi@example.org',
    description=open('package.xml').read().split('<description>')[1].split('</description>')[0],
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'jimi = jimi_bringup.cli.main:main',
            'talker = jimi_bringup.demo_nodes:talker_main',
            'listener = jimi_bringup.demo_nodes:listener_main',
            'heartbeat = jimi_bringup.test_nodes:heartbeat_main',
            'relay = jimi_bringup.test_nodes:relay_main',
            'foxglove_bridge = jimi_bringup.launching.foxglove_bridge:main',
            'arm_robot = jimi_bringup.launching.arm_robot:main',
            'robot_tf_publisher = jimi_bringup.launching.robot_tf_publisher:main',
        ],
        # `ros2 jimi <verb>` on a full ROS 2 install (ros2cli finds command extensions here)
        'ros2cli.command': ['jimi = jimi_bringup.cli.ros2_extension:JimiCommand'],
        # composable nodes, by executable name (jimi launch composes them: docs/launch.md)
        'jimi_components': [
            'heartbeat = jimi_bringup.test_nodes:Heartbeat',
            'relay = jimi_bringup.test_nodes:Relay',
        ],
    },
)
