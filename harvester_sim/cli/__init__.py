"""The ``harvester-sim`` command line: thin wrappers that parse, call the library, print."""
