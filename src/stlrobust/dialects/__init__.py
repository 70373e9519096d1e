"""The specification dialects: ``plain`` (plain STL, the base) and ``lawbreaker`` (a
package: LawBreaker's traffic-law files, their signals, printers and semantics). Each
brings its grammar file, tree builder, document assembly and syntax-error hints to the
parser driver (``stlrobust.parser``, whose ``DIALECTS`` table names them); adding a dialect
is a module here and a row there."""
