from setuptools import find_packages, setup

package_name = 'movrec'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # The tag editor's page (HTML/CSS/JS) is served from the package directory: installed with the
    # package by pip (editable or not) and by colcon build.
    package_data={'movrec.tagging.editor': ['static/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy'],
    zip_safe=True,
    maintainer='movrec maintainers',
    maintainer_email='maintainers@movrec.invalid',
    description='Command-line tools of the movement recognition workspace: train, evaluate, experiments, bags, launch.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': ['movrec = movrec.cli:main'],
    },
)
