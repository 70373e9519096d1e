"""fixdrive_core: the FixDrive method, composed from stlrobust and mudrive.

From a driving record that broke a law: find the violation and near-miss moments, draw
them, build a multimodal prompt, get μDrive repairs from an LLM (or from a search that
needs no LLM), replay the scenario with each repair and keep the ones that pass.
The LLM and the simulator sit behind small plug-in protocols (``fixdrive_core.protocols``).

Importing the package does no work.
"""

from __future__ import annotations

from stlrobust._lazy import lazy_exports


__version__ = "0.1.0"

# public name -> module that defines it (loaded on first access, PEP 562)
_EXPORTS: dict[str, str] = {
    "Scene": "fixdrive_core.scene",
    "Record": "fixdrive_core.scene",
    "RecordMeta": "fixdrive_core.scene",
    "RoadMap": "fixdrive_core.scene",
    "read_record": "fixdrive_core.records.io",
    # the front half of the method: localise, draw, prompt, propose
    "FixdriveError": "fixdrive_core.errors",
    "FixdriveInputError": "fixdrive_core.errors",
    "PluginError": "fixdrive_core.errors",
    "ProposalError": "fixdrive_core.errors",
    "PipelineError": "fixdrive_core.errors",
    # (the verb itself is fixdrive_core.localise.localise: importing the submodule would
    # replace a package attribute of the same name)
    "localise_record": "fixdrive_core.localise",
    "Localisation": "fixdrive_core.localise",
    "LawMoments": "fixdrive_core.localise",
    "Moment": "fixdrive_core.localise",
    "plot_robustness": "fixdrive_core.localise",
    "render_scene": "fixdrive_core.render",
    "render_moment": "fixdrive_core.render",
    "build_prompt": "fixdrive_core.prompt",
    "Prompt": "fixdrive_core.prompt",
    "law_statement": "fixdrive_core.laws",
    "LlmProposer": "fixdrive_core.llm",
    "OpenAiClient": "fixdrive_core.llm",
    "LlmClient": "fixdrive_core.protocols",
    "LlmRequest": "fixdrive_core.protocols",
    "LlmReply": "fixdrive_core.protocols",
    "RepairProposer": "fixdrive_core.protocols",
    "RepairRequest": "fixdrive_core.protocols",
    "RepairCandidate": "fixdrive_core.protocols",
    "Proposals": "fixdrive_core.protocols",
    # the repair loop: search, verify, report
    "Pipeline": "fixdrive_core.pipeline",
    "PipelineConfig": "fixdrive_core.config",
    "SearchConfig": "fixdrive_core.config",
    "SearchProposer": "fixdrive_core.search",
    "Verifier": "fixdrive_core.verify",
    "RepairReport": "fixdrive_core.report",
    "run_benchmark": "fixdrive_core.benchmark",
    # the built-in simulator and its scenarios
    "simulate": "fixdrive_core.sim.engine",
    "BuiltinSimulator": "fixdrive_core.sim.simulator",
    "SumoSimulator": "fixdrive_core.sim.sumo",
    "Simulator": "fixdrive_core.protocols",
    "SimulationRequest": "fixdrive_core.protocols",
    "SimulationResult": "fixdrive_core.protocols",
    "Executor": "fixdrive_core.protocols",
    "load_scenario": "fixdrive_core.scenarios.catalog",
    "Scenario": "fixdrive_core.scenarios.schema",
}
_SUBMODULES: set[str] = {"scene", "records", "errors", "localise", "render", "prompt", "laws", "scene_facts", "llm", "protocols", "testing", "config", "search", "verify", "pipeline", "report", "benchmark", "sim", "scenarios"}



__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
