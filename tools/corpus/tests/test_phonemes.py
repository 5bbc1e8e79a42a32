import ctypes.util

import pytest

from vtlcorpus import phonemes, plan
from vtlcorpus.phonemes import Segment, UnknownPhonemeError, map_name, to_segments


def test_unknown_symbol_raises_instead_of_becoming_a_pause():
    with pytest.raises(UnknownPhonemeError) as e:
        map_name("ʘ", "en", "click test")
    assert "ʘ" in str(e.value) and "click test" in str(e.value)


def test_language_switch_marker_is_rejected():
    with pytest.raises(UnknownPhonemeError):
        to_segments([("(en)", 0.01), ("a", 0.1)], "cmn")


def test_rhotic_and_diphthongs_map_to_jd3_gestures():
    assert map_name("ɑːɹ", "en") == ("a:6",)
    assert map_name("eɪ", "en") == ("e", "I")
    assert map_name("ɾ", "en") == ("d",)
    assert map_name("ɾ", "de") == ("R",)
    assert map_name("ts.h", "cmn") == ("tS",)


def test_w_is_capped_and_total_duration_kept():
    events = [("", 0.2), ("w", 0.15), ("ɪ", 0.08), ("n", 0.07)]
    segs = to_segments(events, "en")
    assert segs[0] == Segment(None, 0.2, "")
    assert segs[1].symbol == "u" and segs[1].duration_s == pytest.approx(phonemes.W_MAX_S)
    assert sum(s.duration_s for s in segs) == pytest.approx(sum(d for _, d in events))
    assert all(s.symbol in phonemes.VTL_SYMBOLS for s in segs if s.symbol)


def test_short_segments_are_lengthened_from_a_neighbour():
    segs = to_segments([("t", 0.005), ("a", 0.2)], "de")
    assert segs[0].duration_s == pytest.approx(phonemes.MIN_SEGMENT_S)
    assert sum(s.duration_s for s in segs) == pytest.approx(0.205)


@pytest.mark.skipif(not ctypes.util.find_library("espeak-ng"), reason="libespeak-ng not installed")
def test_every_corpus_sentence_maps_without_unknown_symbols():
    from vtlcorpus.espeak import Espeak

    es = Espeak()
    texts = [("en", t) for _, t in plan.harvard()] + [(lang, synth) for lang, _, synth in plan.other_languages()]
    for lang, text in texts:
        utt = es.speak(text, lang, 175)
        segs = to_segments(utt.phonemes, lang, text)
        assert any(s.symbol for s in segs), text


@pytest.mark.skipif(not ctypes.util.find_library("espeak-ng"), reason="libespeak-ng not installed")
def test_utterance_final_l_is_kept():
    from vtlcorpus.espeak import Espeak

    utt = Espeak().speak("a well.", "en", 175)
    names = [n for n, _ in utt.phonemes if n]
    assert names[-2:] == ["ɛ", "l"]
    assert all(d > 0 for _, d in utt.phonemes)


@pytest.mark.skipif(not ctypes.util.find_library("espeak-ng"), reason="libespeak-ng not installed")
def test_espeak_output_does_not_depend_on_what_ran_before():
    from vtlcorpus.espeak import Espeak, speak_fresh

    first = speak_fresh("Acid burns holes in wool cloth.", "en", 180)
    Espeak().speak("Der Hund schläft unter dem alten Baum.", "de", 150)  # history in this process
    again = speak_fresh("Acid burns holes in wool cloth.", "en", 180)
    assert first.phonemes == again.phonemes
    assert first.audio.tobytes() == again.audio.tobytes()
