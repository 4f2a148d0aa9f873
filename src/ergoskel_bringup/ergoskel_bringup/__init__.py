"""Launch and parameter files of ergoskel; no code of its own."""
