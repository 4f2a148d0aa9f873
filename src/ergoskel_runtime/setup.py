from setuptools import find_packages, setup

package_name = 'ergoskel_runtime'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': '.'},  # flat layout, declared: pip -e puts this folder on sys.path
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'matplotlib', 'PyYAML', 'rosbags', 'zstandard',
                      'lz4', 'tqdm', 'distributed', 'threadpoolctl'],
    # mcap: an independent reader; scipy and urdfdom-py check the view's frames and URDF
    extras_require={'test': ['pytest', 'mcap', 'scipy', 'urdfdom-py']},
    zip_safe=True,
    maintainer='ergoskel developers',
    maintainer_email='dev@ergoskel.org',
    description='The ergoskel graph in one process: lift bags in, every signal, a summary and figures out; bag reading and writing, the report, replay comparison and fault injection.',
    license='Apache-2.0',
)
