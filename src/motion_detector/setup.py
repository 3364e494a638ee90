from setuptools import find_packages, setup

package_name = 'motion_detector'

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
    description='Autotag-style motion detection on skeleton joints: segments movements, hands on the hand trajectory.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'motion_detector_node = motion_detector.node:main',
            'motion_detector_group = motion_detector.group:main',
        ],
    },
)
