"""The autopilot's MAVLink parameters, one idea per module:

``encoding`` (wire types, float32, value text), ``spec`` (one parameter's declaration),
``table`` (the values in force), ``service`` (the MAVLink parameter protocol), ``packed``
(ArduPilot's ``@PARAM/param.pck``, served over MAVLink FTP), ``files`` (``.parm`` save/load),
``renames`` (old names in saved files), ``settings`` (GCS failsafe, guidance defaults, manual limits),
``configs`` (``ParamConfigs``, ``effective_configs``), ``bindings`` (parameter <-> field,
generated from the field declarations of ``core.fields``), ``apply`` (live changes,
``ConfigParamTable``), ``docs`` (the Markdown table). Reasoning: docs/parameters.md.
"""
