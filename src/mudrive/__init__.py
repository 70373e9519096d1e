"""mudrive: the μDrive rule language for adjusting an autonomous vehicle's planner.

Parse, check, format and compile programs, generate the strict JSON Schema for LLM
function calling, and embed the interpreter in a planner::

    import mudrive
    program = mudrive.parse(text)
    mudrive.check(program)
    decision = mudrive.Interpreter(program).step(state, time_s)

Importing the package does no work: the grammar is built on first use.
"""

from __future__ import annotations

from stlrobust._lazy import lazy_exports


__version__ = "0.1.0"

# public name -> module that defines it (loaded on first access, PEP 562)
_EXPORTS: dict[str, str] = {
    "PlannerParameters": "mudrive.parameters",
    "APOLLO_9_DEFAULTS": "mudrive.parameters",
    "Manoeuvre": "mudrive.parameters",
    "ManoeuvreRequest": "mudrive.parameters",
    "parse": "mudrive.parser",
    "format": "mudrive.api",
    "check": "mudrive.checker",
    "diagnose": "mudrive.checker",
    "normalize": "mudrive.checker",
    "json_schema": "mudrive.schema",
    "tool_definition": "mudrive.schema",
    "response_format": "mudrive.schema",
    "strict_violations": "mudrive.schema",
    "to_json": "mudrive.jsonio",
    "from_json": "mudrive.jsonio",
    "compile_apollo": "mudrive.backend_apollo",
    "ApolloProgram": "mudrive.backend_apollo",
    "Catalogue": "mudrive.catalogue",
    "default_catalogue": "mudrive.catalogue",
    "load_catalogue": "mudrive.catalogue",
    "Program": "mudrive.ast",
    "Rule": "mudrive.ast",
    "Diagnostic": "mudrive.errors",
    "JsonPath": "mudrive.errors",
    "MudriveError": "mudrive.errors",
    "MudriveSyntaxError": "mudrive.errors",
    "MudriveCheckError": "mudrive.errors",
    "MudriveSchemaError": "mudrive.errors",
    "MudriveCompileError": "mudrive.errors",
    "MudriveCatalogueError": "mudrive.errors",
    "Interpreter": "mudrive.interpreter",
    "Decision": "mudrive.interpreter",
    "Conflict": "mudrive.interpreter",
    "MudriveRuntimeError": "mudrive.compile_rules",
    "SensedState": "mudrive.state",
    "SensedStateError": "mudrive.state",
    "from_lawbreaker_trace": "mudrive.state",
    "Timeline": "mudrive.replay",
}
_SUBMODULES: set[str] = {"parameters", "ast", "catalogue", "errors", "state", "interpreter", "compile_rules", "replay"}



__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
