"""System identification: frequency responses (CIFER practice), transfer-function and
grey-box fits with Cramér–Rao bounds, polynomial models (ARX/OE/BJ), model families and
multiplicative uncertainty, model files and reports. Pure numerics except the report and
model-file writers; logs come in through `gcs.logs`.
"""

__all__ = []
