"""NICO perceives its user through its own eyes.

The participant sits across the table in the scene (:mod:`~nicosim.eyes.stand_in`: a stand-in
whose face screen plays their clip), the left eye camera renders what it sees
(:mod:`~nicosim.eyes.camera`), the neck keeps the face in view (:mod:`~nicosim.eyes.neck`),
and the perception reads the eye's images instead of the clip's frames
(:mod:`~nicosim.eyes.sensing`); :mod:`~nicosim.eyes.config` says where the participant sits
and at what resolution the eye sees (``nicosim replay --sensing eyes``).
"""
