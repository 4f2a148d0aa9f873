"""Where lift bags come from: the lift generator and its trial library, and the C3D importer for motion-capture recordings."""
