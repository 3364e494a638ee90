from setuptools import find_packages, setup

package_name = 'movement_synthesis'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy'],
    zip_safe=True,
    maintainer='movrec maintainers',
    maintainer_email='maintainers@movrec.invalid',
    description='Synthesised skeleton recordings and test fixtures (ROS-free; not needed on a robot).',
    license='Apache-2.0',
    tests_require=['pytest'],
)
