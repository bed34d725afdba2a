from setuptools import find_packages, setup

package_name = 'knee_bags'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='kneesim maintainers',
    maintainer_email='maintainers@kneesim.invalid',
    description='Record, replay, recover, import and compare kneesim runs as rosbag2 MCAP bags.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'recorder = knee_bags.ros.recorder_node:main',
            'player = knee_bags.ros.player_node:main',
            'bag = knee_bags.core.cli:main',
        ],
    },
)
