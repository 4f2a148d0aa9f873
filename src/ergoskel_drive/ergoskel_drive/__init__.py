"""ergoskel_drive: the hip motor behind a CiA 402 servo drive over CAN (canopen, python-can)."""
