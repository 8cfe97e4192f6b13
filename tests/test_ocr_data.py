"""The OCR word set: letter.data written and read back unchanged (and Taskar's trailing tabs accepted), every
broken line refused in one line naming the file and line, the generated words drawn from wordfreq's English
list in 10 folds, and word pictures cut back into their letters by the documented rule."""

from __future__ import annotations

import numpy as np
import pytest

from learch_torch.tasks.ocr.glyphs import HEIGHT, WIDTH, normalise, segment_word, word_picture
from learch_torch.tasks.ocr.letters import (
    GeneratedOcr,
    OcrWords,
    english_words,
    generate,
    read_letter_data,
    write_letter_data,
)


@pytest.fixture(scope="module")
def small() -> OcrWords:
    return generate(GeneratedOcr(seed=3, words=30))


def test_generated_words_are_distinct_english_words_in_ten_folds(small):
    assert len(set(small.words)) == 30 and set(small.words) <= set(english_words(20000))
    assert all(3 <= len(w) <= 12 and w.isalpha() for w in small.words)
    assert np.bincount(small.folds, minlength=10).tolist() == [3] * 10
    for word, img in zip(small.words, small.images, strict=True):
        assert img.shape == (len(word), HEIGHT, WIDTH) and set(np.unique(img)) <= {0, 1}
        assert img.reshape(len(word), -1).sum(1).min() > 0  # every letter has ink
    again = generate(GeneratedOcr(seed=3, words=30))
    assert again.words == small.words and all(
        np.array_equal(a, b) for a, b in zip(again.images, small.images, strict=True)
    )


def test_letter_data_round_trip_and_taskar_trailing_tabs(small, tmp_path):
    path = write_letter_data(tmp_path / "letter.data", small)
    back = read_letter_data(path)
    assert (
        back.words == small.words
        and np.array_equal(back.folds, small.folds)
        and np.array_equal(back.ids, small.ids)
    )
    assert all(np.array_equal(a, b) for a, b in zip(back.images, small.images, strict=True))
    first = path.read_text().splitlines()[0].split("\t")
    assert first[:6] == ["1", small.words[0][0], "2", "0", "1", "0"] and len(first) == 134
    tabbed = tmp_path / "tabbed.data"
    tabbed.write_text("".join(line + "\t\n" for line in path.read_text().splitlines()))
    assert read_letter_data(tabbed).words == small.words


def _broken(tmp_path, small, edit):
    lines = write_letter_data(tmp_path / "ok.data", small).read_text().splitlines()
    fields = [line.split("\t") for line in lines]
    edit(fields)
    bad = tmp_path / "bad.data"
    bad.write_text("\n".join("\t".join(f) for f in fields) + "\n")
    return bad


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda f: f[1].pop(), r"bad.data: line 2: expected 134 tab-separated fields"),
        (lambda f: f[0].__setitem__(1, "A"), r"bad.data: line 1: the letter must be one of a-z"),
        (lambda f: f[0].__setitem__(5, "10"), r"bad.data: line 1: fold must be 0-9"),
        (lambda f: f[2].__setitem__(9, "2"), r"bad.data: line 3: pixels must be 0 or 1"),
        (lambda f: f[0].__setitem__(3, "x"), r"bad.data: line 1: id, next_id, word_id, position, fold"),
        (lambda f: f[0].__setitem__(2, "7"), r"bad.data: line 2: letter 2 does not continue word 0"),
        (lambda f: f[-1].__setitem__(2, "99999"), r"bad.data: the last word \(29\) does not end"),
    ],
)
def test_a_broken_letter_data_line_is_refused_naming_file_and_line(tmp_path, small, edit, message):
    with pytest.raises(ValueError, match=message):
        read_letter_data(_broken(tmp_path, small, edit))


def test_missing_and_empty_files_are_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.data does not exist"):
        read_letter_data(tmp_path / "nothing.data")
    (tmp_path / "empty.data").write_text("\n")
    with pytest.raises(ValueError, match="empty.data: no letters"):
        read_letter_data(tmp_path / "empty.data")


def test_bad_generator_settings_are_one_line_errors():
    with pytest.raises(ValueError, match="task.data.generated.words must be at least 1"):
        GeneratedOcr(words=0)
    with pytest.raises(ValueError, match="task.data.generated.vocabulary must be a non-negative integer"):
        GeneratedOcr(vocabulary=2.5)
    with pytest.raises(ValueError, match="task.data.generated.distortion must be a number in"):
        GeneratedOcr(distortion=-1.0)


def test_a_word_picture_is_cut_into_its_letters_and_a_strip_into_16x8_letters(small):
    rng = np.random.default_rng(5)
    for word in ("minimum", "jazz", "quick"):
        letters = segment_word(word_picture(word, rng))
        assert letters.shape == (len(word), HEIGHT, WIDTH)
    strip = np.concatenate(list(small.images[0]), axis=1) * 255  # Taskar's letters side by side, white ink
    assert np.array_equal(segment_word(strip.astype(np.uint8)), small.images[0])
    assert np.array_equal(segment_word((255 - strip).astype(np.uint8)), small.images[0])  # dark ink
    with pytest.raises(ValueError, match="holds no ink"):
        segment_word(np.full((20, 30), 255, np.uint8))
    with pytest.raises(ValueError, match="holds no ink"):  # blank, in the shape of a strip of 5 letters
        segment_word(np.full((HEIGHT, 5 * WIDTH), 255, np.uint8))


def test_normalise_keeps_a_thin_letter_thin_and_centred():
    bar = np.zeros((40, 40), np.float32)
    bar[5:35, 19:21] = 1.0  # an 'l': 30 high, 2 wide
    out = normalise(bar)
    assert out.shape == (HEIGHT, WIDTH) and out.any(1).all()  # the full height
    assert set(np.nonzero(out.any(0))[0]) <= {3, 4}  # one pixel wide, in the middle (not stretched to 8)


@pytest.mark.parametrize("train_on", ["fold", "rest"])
@pytest.mark.parametrize("val_fold", [1, None])
def test_the_fold_rule_partitions_the_ten_folds(train_on, val_fold):
    from learch_torch.tasks.ocr.task import split_folds

    parts = {s: split_folds(s, 0, train_on, val_fold) for s in ("train", "val", "test")}
    assert sorted(parts["train"] + parts["val"] + parts["test"]) == list(range(10))
    assert parts["val"] == ([] if val_fold is None else [1])
    small, large = ("train", "test") if train_on == "fold" else ("test", "train")
    assert parts[small] == [0] and len(parts[large]) == (9 if val_fold is None else 8)
