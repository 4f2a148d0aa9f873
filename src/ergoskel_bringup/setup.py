from glob import glob

from setuptools import setup

package_name = 'ergoskel_bringup'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest', 'numpy', 'PyYAML', 'scipy']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='Parameter and launch files of the ergoskel stack, and its graph in one process.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['graph = ergoskel_bringup.graph:main',
                                    'loop = ergoskel_bringup.graph:main_loop',
                                    'estimation = ergoskel_bringup.graph:main_estimation',
                                    'graph_canopen = ergoskel_bringup.graph:main_canopen',
                                    'loop_canopen = ergoskel_bringup.graph:main_loop_canopen']},
)
