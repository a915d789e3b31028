"""C from CasADi Functions: the C real types and their flags, polishing CasADi's C,
the model wrappers' template context, self-test points and the compiler. Imports only
:mod:`runtime.base`; used by the derivation (``formation generate``) and the C export."""
