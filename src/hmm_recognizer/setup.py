from setuptools import find_packages, setup

package_name = 'hmm_recognizer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'hmmlearn'],
    zip_safe=True,
    maintainer='movrec maintainers',
    maintainer_email='maintainers@movrec.invalid',
    description='Gaussian hidden Markov model movement recognizer (ROS-free core on hmmlearn, and ROS 2 node).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'hmm_recognizer_node = hmm_recognizer.node:main',
        ],
    },
)
