"""Pictures of plans: the interactive 3-D scene (``scene``, viser) and the static figures
(``plots``, matplotlib). Import the module you need: the scene's import starts nothing, but it
loads viser, which the figures do not need."""
