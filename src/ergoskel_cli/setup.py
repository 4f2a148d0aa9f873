from setuptools import find_packages, setup

package_name = 'ergoskel_cli'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest', 'numpy', 'PyYAML']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='The ergoskel command: parses arguments and dispatches to the runtime, the trials, the lab tools and the safety proof.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['ergoskel = ergoskel_cli.cli:main']},
)
