"""Articulatory corpus generator: text -> espeak-ng phonemes -> VocalTractLab audio + face shapes.

The package is split by job: ``espeak`` (text to timed phonemes and a pitch contour),
``phonemes`` (IPA to VocalTractLab symbols), ``anatomy`` (speaker files for several vocal tracts),
``tract`` (segments to a tract-state sequence), ``face`` (tract states to iBUG points),
``clip`` (one clip end to end), ``sync`` (audio/mouth sync check), ``plan`` (which clips to make),
``manifest`` and ``render`` (the PNG), driven by ``cli``.
"""

__version__ = "1.0.0"
