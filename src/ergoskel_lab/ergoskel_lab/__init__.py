"""Lab tools over lift bags: sensor calibration into a parameter file, validation against force plate and markers, and the seed's experiments."""
