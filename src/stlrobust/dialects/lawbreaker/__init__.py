"""The LawBreaker specification dialect, in one place (after LawBreaker's ``AVScenarios.g4``
and its rtamt 0.2.8 monitor):

* ``syntax``: the grammar hook-up (``grammars/lawbreaker_stl.lark``), tree builder,
  document assembly, how ``dialect="auto"`` recognises it and its syntax-error hints;
* ``printer``: the formula back in the dialect, and as the rtamt text LawBreaker hands rtamt;
* ``signals``: the signal table and named constants of a LawBreaker text;
* ``semantics``: LawBreaker's own robustness numbers (``semantics="lawbreaker"``).

Importing this package loads none of them (``syntax`` needs Lark, ``semantics`` numpy).
"""
