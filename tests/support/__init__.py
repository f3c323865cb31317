"""Helpers the tests share: scenarios and budgets (``scenarios``), hand-checkable planner problems
(``problems``), one poll-with-a-deadline (``waiting``), the app and its clients (``api``), a real
``gpso serve`` (``server``), the viser client (``viser_client``), the job queue's checks
(``queue``) and the scripted and MAVSDK vehicles (``vehicles``). Nothing imports a conftest."""
