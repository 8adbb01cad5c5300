"""Readers of the real datasets (Victoria Park, MRCLAM), read as shipped: their folder is an argument,
never copied (:mod:`.loaders`)."""
