"""Thin pythonfmu wrappers of the components, and the build step that writes .fmu files.

``fmus/slaves/`` holds the slave classes. They run only inside a built FMU, where the build
step has placed them next to a copy of ``components/`` and the model data in one package with
a unique, content-hashed name (so an FMU never picks up, or clashes with, another copy of our
code in the host's ``sys.modules``).
"""
