"""actdesign's design layer: design spaces, objectives, convex and nonlinear back ends, studies, reports, CLI."""

__all__: list[str] = []
