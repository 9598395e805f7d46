"""Deploying a certified controller: the controller card, its runtime, the generated C code.

Layer: above `fuzzypdc.robot`, below `fuzzypdc.study`.

- `fuzzypdc.deploy.card`: the controller card, one JSON document (schema
  ``fuzzypdc/deploy/card.schema.json``) with the premises, the rule order, the gains, ``P``, the
  conditions, the certificate and the certified region; `load_card` re-runs the certificate.
- `fuzzypdc.deploy.runtime`: a plain-numpy evaluator of a card (no numba, no cvxpy).
- `fuzzypdc.deploy.codegen`: C99 code of a card's controller.

Nothing is imported here, so that ``import fuzzypdc.deploy.runtime`` stays light.
"""
