"""Built-in frameworks. Each module exposes ``FRAMEWORK``, registered via entry points."""
