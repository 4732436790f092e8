from glob import glob

from setuptools import find_packages, setup

package_name = 'jimi_estimator'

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
            'hyposea_estimator = jimi_estimator.hyposea_estimator_node:main',
            'robot_state_estimator = jimi_estimator.robot_state_estimator_node:main',
            'sysid = jimi_estimator.sysid_cli:main',
            'make_dataset = jimi_estimator.make_dataset:main',
        ],
        # composable nodes, by executable name (jimi launch composes them: docs/launch.md)
        'jimi_components': [
            'hyposea_estimator = jimi_estimator.hyposea_estimator_node:HypoSeaEstimatorNode',
            'robot_state_estimator = '
            'jimi_estimator.robot_state_estimator_node:RobotStateEstimatorNode',
        ],
    },
)
