from setuptools import setup

package_name = 'his_mem_node'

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
    description='Motion-mode energy detector node (thesis Ch 3): VehicleState in, ModeEnergy out.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mem_node = his_mem_node.mem_node:main',
            'nn_node = his_mem_node.nn_node:main',
            'state_estimator_node = his_mem_node.state_estimator_node:main',
        ],
    },
)
