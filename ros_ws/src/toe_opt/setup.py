"""ament_python package definition for toe_opt."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'toe_opt'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*', 'data/reference/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/launch', glob('launch/*.py')),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='ToeTune developers',
    maintainer_email='dev@toetune.invalid',
    description='Toe stiffness by hybrid trajectory optimisation, and the optimizer node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'solve = toe_opt.solve_cli:main',
            'optimizer = toe_opt.optimizer_node:main',
            'sweep = toe_opt.sweep_cli:main',
            'verify = toe_opt.verify_cli:entry',
            'spring_curve = toe_opt.spring_curve_cli:main',
            'model_study = toe_opt.model_study_cli:main',
            'reference_controller = toe_opt.reference_controller_node:main',
        ],
    },
)
