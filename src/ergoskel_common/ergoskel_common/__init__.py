"""Shared pieces of the ergoskel stack that are not a pipeline stage."""
