from setuptools import find_packages, setup

package_name = 'ergoskel_motor_sim'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'control'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='Motor stage of ergoskel: the geared DC motor strapped to the hip and its current drive, discretised exactly.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'motor = ergoskel_motor_sim.motor_node:main',
        ],
    },
)
