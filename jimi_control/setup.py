from glob import glob

from setuptools import find_packages, setup

package_name = 'jimi_control'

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
            'centroidal_controller = jimi_control.centroidal_controller_node:main',
            'hyposea_torque_controller = jimi_control.hyposea_torque_controller_node:main',
            'sysid_exciter = jimi_control.sysid_exciter_node:main',
        ],
        # composable nodes, by executable name (jimi launch composes them: docs/launch.md)
        'jimi_components': [
            'centroidal_controller = '
            'jimi_control.centroidal_controller_node:CentroidalControllerNode',
            'hyposea_torque_controller = '
            'jimi_control.hyposea_torque_controller_node:HypoSeaTorqueControllerNode',
            'sysid_exciter = jimi_control.sysid_exciter_node:SysIdExciterNode',
        ],
    },
)
