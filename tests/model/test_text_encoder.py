"""The text encoder drops trailing padding before BERT runs, and that changes no output value."""

from __future__ import annotations

import torch
from model_test_helpers import tiny_config

from geolang_core.model import build_model


def _encoder():
    torch.manual_seed(0)
    return build_model(tiny_config()).eval().text


def test_trailing_padding_is_dropped_and_changes_nothing(texts):
    enc = _encoder()
    tok = enc.tokenize(texts)
    ids, mask = tok['input_ids'], tok['attention_mask']
    used = int(mask.sum(1).max())
    assert used < ids.shape[1]  # the tokenizer pads to max_tokens
    with torch.no_grad():
        words, pad_mask, sentence = enc(ids, mask)
        hidden = enc.bert(input_ids=ids, attention_mask=mask).last_hidden_state  # every column
    assert words.shape[:2] == (len(texts), used)
    assert torch.equal(pad_mask, mask[:, :used] == 0)
    torch.testing.assert_close(words, enc.word_proj(hidden)[:, :used], rtol=1e-4, atol=1e-5)
    keep = mask.unsqueeze(-1).float()
    pooled = enc.state_proj((hidden * keep).sum(1) / keep.sum(1))
    torch.testing.assert_close(sentence, pooled, rtol=1e-4, atol=1e-5)


def test_a_column_that_any_text_uses_is_kept(texts):
    enc = _encoder()
    tok = enc.tokenize(texts)
    ids, mask = tok['input_ids'].clone(), tok['attention_mask'].clone()
    column = int(mask.sum(1).max()) + 2  # past every text's last token
    mask[0, column] = 1  # one text uses it
    words, pad_mask, _ = enc(ids, mask)
    assert words.shape[1] == column + 1
    assert not pad_mask[0, column] and pad_mask[1, column]
    mask[:] = 0  # no token at all: one column stays, so the shapes stay valid
    assert enc(ids, mask)[0].shape[1] == 1
