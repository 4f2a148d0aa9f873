from setuptools import find_packages, setup

package_name = 'ergoskel_replay'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'matplotlib', 'scipy', 'PyYAML', 'rosbags'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='The ergoskel graph without ROS: lift bags in, every signal, a summary and '
                'figures out; fault injection and the safety sweep; the lift generator, '
                'calibration, validation and the seed\'s experiments.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['ergoskel = ergoskel_replay.cli:main']},
)
