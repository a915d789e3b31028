"""Tests of the derivation (derive/): the model files, eq. (1)-(8), Remark 4, the audit,
the code generation of generated/<model>/ and `formation check` / `generate`."""
