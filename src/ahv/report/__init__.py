"""Reports: the paper-reproduction report (``ahv reproduce``), HTML and figures."""
