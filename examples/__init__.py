"""The shipped example configurations (``*.toml``), loadable by name.

``bottomfollow design paper_sinusoid`` (and every command that takes CONFIG)
accepts the name of a file here without its suffix.
"""
