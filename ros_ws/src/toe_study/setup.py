"""ament_python package definition for toe_study (ROS-free library, no executables)."""
from setuptools import find_packages, setup

PACKAGE = 'toe_study'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='ToeTune developers',
    maintainer_email='dev@toetune.invalid',
    description='The toe-stiffness study data and model-vs-experiment comparison.',
    license='Apache-2.0',
)
