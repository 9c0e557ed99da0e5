"""Reports: the paper-reproduction report (``ahv reproduce``), HTML and figures.

* :mod:`ahv.report.reproduce` -- the tasks (Tables 1-2, the Fig. 2-4 scenarios) and :func:`reproduce`,
  which writes ``report.html``, ``summary.json``, figures and time histories into a directory;
* :mod:`ahv.report.checks` -- the paper's Section 5 statements as checks on simulated runs;
* :mod:`ahv.report.paper` -- the published numbers and tolerances;
* :mod:`ahv.report.formatting` -- the one formatting rule shared by the HTML and its tests;
* :mod:`ahv.report.html` -- the self-contained HTML page;
* :mod:`ahv.report.choices` -- the modelling choices the paper leaves open, with this run's settings.

The ``ahv reproduce`` command is in :mod:`ahv.cli.report`.
"""
