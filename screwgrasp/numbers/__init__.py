"""``make numbers``: the measurements the README quotes, run as their own commands, kept in docs/numbers.json.

* :mod:`screwgrasp.numbers.measurement` — what one measurement is (its command lines, how to read
  their output, how to write its README text) and the readers of outputs that are not ``--json``;
* :mod:`screwgrasp.numbers.entries` — the registry: every figure of README.md comes from one entry;
* :mod:`screwgrasp.numbers.runner` — runs entries as subprocesses and merges them into numbers.json
  with the commit, the date and the machine;
* :mod:`screwgrasp.numbers.readme` — rewrites the marked regions of README.md (and, with
  :mod:`screwgrasp.numbers.doc_tables`' renderers, of the docs) from numbers.json;
* :mod:`screwgrasp.numbers.doc_tables` — the docs' generated tables and figures, per doc file.
"""
