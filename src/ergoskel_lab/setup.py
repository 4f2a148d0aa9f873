from setuptools import find_packages, setup

package_name = 'ergoskel_lab'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'matplotlib', 'control'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description="Lab tools over lift bags: sensor calibration into a parameter file, validation against force plate and markers, the seed's experiments, and the PID gain tuner.",
    license='Apache-2.0',
)
