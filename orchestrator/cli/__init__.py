"""The ``amb-cosim`` command line: :mod:`.main` (the parser and the exit codes) and one module
per command family (:mod:`.build`, :mod:`.run`, :mod:`.sweep`, :mod:`.analyze`, :mod:`.studies`)."""
