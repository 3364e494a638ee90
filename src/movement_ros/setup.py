from setuptools import find_packages, setup

package_name = 'movement_ros'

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
    description='ROS helpers shared by the nodes: QoS, parameters, fault counting, recognizer node, recorder.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'recognition_recorder = movement_ros.recorder:main',
            'letter_listener = movement_ros.letter_listener:main',
            'house_fusion = movement_ros.house_fusion:main',
            'hri_bridge = movement_ros.hri_bridge:main',
        ],
    },
)
