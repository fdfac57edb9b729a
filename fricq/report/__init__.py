"""Reporting: terminal text, Markdown, HTML, JUnit/CSV and figures of the library's results.

Every function here takes a result object of :mod:`fricq.identify`, :mod:`fricq.validate`,
:mod:`fricq.compensate`, :mod:`fricq.batch` or :mod:`fricq.rt` and only formats or draws it;
the commands in :mod:`fricq.cli` call them.
"""
