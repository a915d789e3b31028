"""Tests of the C: the exported controller (runtime/fsmc, runtime/export), its error
contract and toolchains, and the C simulation backend with its cache."""
