from setuptools import find_packages, setup

package_name = 'jimi_driver'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='JIMI team',
    maintainer_email='jimi@example.org',
    description=open('package.xml').read().split('<description>')[1].split('</description>')[0],
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'motor_board_driver = jimi_driver.motor_board_driver:main',
            'vicon_bridge = jimi_driver.vicon_bridge:main',
        ],
        # composable nodes, by executable name (jimi launch composes them: docs/launch.md)
        'jimi_components': [
            'motor_board_driver = jimi_driver.motor_board_driver:MotorBoardDriver',
            'vicon_bridge = jimi_driver.vicon_bridge:ViconBridge',
        ],
    },
)
