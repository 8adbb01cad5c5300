"""The app tier: scenario and mission files (:mod:`.config`), the writers of run folders (:mod:`.writers`),
figures (:mod:`.plotting`), the reproduction report (:mod:`.report`) and the ``pgr`` command (:mod:`.cli`).
The app imports the studies and the library; nothing imports the app."""
