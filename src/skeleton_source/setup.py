from setuptools import find_packages, setup

package_name = 'skeleton_source'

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
    description='Replays recorded depth-camera skeleton streams from rosbag2 bags, publishing skeletons and /clock.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'skeleton_source_node = skeleton_source.node:main',
        ],
    },
)
