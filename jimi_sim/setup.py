from glob import glob

from setuptools import find_packages, setup

package_name = 'jimi_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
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
            'simulator = jimi_sim.simulator_node:main',
            'board_emulator = jimi_sim.board_emulator_node:main',
            'vicon_emulator = jimi_sim.vicon_emulator_node:main',
            'scenarios = jimi_sim.scenarios:main',
        ],
        # composable nodes, by executable name (jimi launch composes them: docs/launch.md)
        'jimi_components': [
            'simulator = jimi_sim.simulator_node:SimulatorNode',
            'board_emulator = jimi_sim.board_emulator_node:BoardEmulatorNode',
        ],
    },
)
