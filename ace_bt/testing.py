"""pytest plugin and helpers for people who test missions and plugins (SPEC "Tests users write").

(Fixtures are added by the framework-core work; this module is registered as the ``ace_bt``
pytest plugin through the ``pytest11`` entry point.)
"""
