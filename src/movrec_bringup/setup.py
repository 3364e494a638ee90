from glob import glob

from setuptools import setup

package_name = 'movrec_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=[],
    # What `ros2 launch movrec_bringup recognition.launch.py` and `movrec launch` read from the install tree.
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
        # House models (movement_common/house.py): not parameter files, so kept apart from them.
        ('share/' + package_name + '/config/houses', sorted(glob('config/houses/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='movrec maintainers',
    maintainer_email='maintainers@movrec.invalid',
    description='Launch file and parameter file of the movement recognition graph.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
