from setuptools import setup

package_name = 'his_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='HIS maintainers',
    maintainer_email='his-maintainers@example.com',
    description='Shared node glue of the HIS stack, the bag recorder, the bag player and the '
                'Foxglove live view.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = his_ros.recorder_node:main',
            'bag_player = his_ros.bag_player:main',
            'live_view_node = his_ros.live_view_node:main',
            'container = his_ros.container:main',
        ],
    },
)
