"""``nfgrip reproduce``: the chapter's figures and tables as experiments, run, cached and judged.

:mod:`.plan` turns experiment files into keyed jobs and runs what the cache does not hold; :mod:`.jobs`
is the work (training, judging; numpy only); :mod:`.claims` the rules that decide each claim (numpy
only); :mod:`.results` the report's numbers from the jobs' payloads (``report.json``, the tables, what
the figures draw). The report is rendered by :mod:`nfgrip_cli.report.reproduce`.
"""
