from setuptools import find_packages, setup

package_name = 'ergoskel_drive'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['ergoskel_drive.eds']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', package_name + '/ergoskel_drive.eds']),
    ],
    install_requires=['setuptools', 'canopen', 'python-can'],
    extras_require={'test': ['pytest']},
    zip_safe=False,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='Drive stage of ergoskel: a CiA 402 servo drive over CAN (canopen, python-can), '
                'and a simulated one to test against.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'drive = ergoskel_drive.drive_node:main',
        ],
    },
)
