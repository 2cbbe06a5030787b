from setuptools import setup

package_name = 'his_plant_node'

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
    description='Simulated vehicle plant node (VehicleState, SuspensionMeasurement, /clock).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = his_plant_node.plant_node:main',
        ],
    },
)
