from setuptools import find_packages, setup

package_name = 'ergoskel_trials'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'PyYAML', 'ezc3d'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='Where lift bags come from: the lift generator and its trial library, and the C3D importer for motion-capture recordings.',
    license='Apache-2.0',
)
