"""The ``etsim`` command: one module per command group, each a thin layer over the library."""
