"""Cache entries and campaign checkpoints are written whole and checked on read: a
truncated, damaged or unchecksummed entry is detected and recomputed, never read; two
processes storing the same entry at once leave one valid entry."""
import json
import multiprocessing
import os

import pytest

from asecli.runner.cache import MANIFEST, StageCache, verified_files
from asecli.runner.durable import Corrupt, seal, unseal, write_atomic


def _entry(tmp_path):
    c = StageCache(tmp_path)
    k = c.key("design", {"a": 1})
    c.store("design", k, {"gamma": 1.25, "v": [1.0, 2.0]}, [("K.json", '{"A": [[0.5]]}\n')])
    return c, k


def test_seal_round_trip_and_every_damage_detected():
    doc = {"campaign": "abc", "retry": False, "row": {"x": 0.1 + 0.2, "n": 3}}
    text = seal(doc)
    assert unseal(text) == doc
    raw = text.encode()
    # every truncation and every single flipped character is refused
    for n in range(len(raw) - 1):   # (the last byte is the newline)
        with pytest.raises(Corrupt):
            unseal(raw[:n].decode(errors="replace"))
    changed = 0
    for i, ch in enumerate(text[:-1]):
        for other in "0x":
            if ch != other:
                with pytest.raises(Corrupt):
                    unseal(text[:i] + other + text[i + 1:])
                changed += 1
    assert changed > len(text)
    with pytest.raises(Corrupt, match="no checksum"):
        unseal(json.dumps(doc))


def test_write_atomic_replaces_whole_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "f.json"
    write_atomic(p, "one\n")
    write_atomic(p, b"two\n")
    assert p.read_text() == "two\n"
    assert [q.name for q in tmp_path.iterdir()] == ["f.json"]


def test_entry_has_a_manifest_of_every_file(tmp_path):
    c, k = _entry(tmp_path)
    d = c.path("design", k, "")
    files = verified_files(d)
    assert set(files) == {"result.json", "K.json"}
    assert set(unseal((d / MANIFEST).read_text())["files"]) == {"result.json", "K.json"}
    assert c.load("design", k) == {"gamma": 1.25, "v": [1.0, 2.0]}


# The kinds of damage done to an entry (docs/reliability.md shows their count).
DAMAGES = ("truncate result", "truncate controller", "flip result", "flip controller",
           "drop manifest", "truncate manifest", "drop controller")


@pytest.mark.parametrize("damage", DAMAGES)
def test_damaged_entry_is_detected_removed_and_recomputed(tmp_path, damage):
    c, k = _entry(tmp_path)
    what, part = damage.split()
    name = {"result": "result.json", "controller": "K.json", "manifest": MANIFEST}[part]
    f = c.path("design", k, name)
    raw = f.read_bytes()
    assert len(raw) > 4
    if what == "truncate":
        f.write_bytes(raw[:len(raw) // 2])
    elif what == "flip":
        i = raw.index(b".")   # a digit's neighbour: still valid JSON, another number
        f.write_bytes(raw[:i + 1] + (b"9" if raw[i + 1:i + 2] != b"9" else b"8") + raw[i + 2:])
        json.loads(f.read_text())
    else:
        f.unlink()
    with pytest.raises(Corrupt):
        verified_files(c.path("design", k, ""))
    assert c.load("design", k) is None          # never read ...
    assert not c.path("design", k, "").exists()  # ... and removed
    assert not [p for p in (tmp_path / "design").iterdir()]
    c.store("design", k, {"gamma": 1.25, "v": [1.0, 2.0]}, [("K.json", '{"A": [[0.5]]}\n')])
    assert c.load("design", k) == {"gamma": 1.25, "v": [1.0, 2.0]}


def test_entry_from_before_manifests_is_recomputed(tmp_path):
    c, k = _entry(tmp_path)
    c.path("design", k, MANIFEST).unlink()
    assert c.path("design", k, "result.json").is_file()
    assert c.load("design", k) is None


def _store_many(root, key, start, n):
    c = StageCache(root)
    start.wait()
    for i in range(n):
        c.store("design", key, {"gamma": 1.25, "i": "same"}, [("K.json", "{}\n")])
        assert c.load("design", key) == {"gamma": 1.25, "i": "same"}


def test_concurrent_stores_of_one_entry_leave_it_valid(tmp_path):
    """Processes storing and reading the same entry at once: every read succeeds (a valid
    entry is never taken away), one valid entry and no temporary is left."""
    key = StageCache(tmp_path).key("design", {"a": 1})
    ctx = multiprocessing.get_context("spawn")
    start = ctx.Event()
    procs = [ctx.Process(target=_store_many, args=(tmp_path, key, start, 50)) for _ in range(4)]
    for p in procs:
        p.start()
    start.set()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0] * 4
    assert sorted(p.name for p in (tmp_path / "design").iterdir()) == [key]
    assert StageCache(tmp_path).load("design", key) == {"gamma": 1.25, "i": "same"}


def test_damaged_campaign_checkpoint_is_recomputed(tmp_path):
    from asecli.campaign import load_campaign, run_campaign
    from asecli.campaign.run import read_checkpoints
    from conftest import MODELS

    path = tmp_path / "c.toml"
    path.write_text('[campaign]\nname = "t"\nsamples = 3\nseed = 1\nanalyses = ["flutter"]\n'
                    f'[base]\nmodel = "{MODELS / "model1.toml"}"\n'
                    '[disperse]\n"structure.k_alpha" = { normal = 0.05 }\n'
                    '[flight]\nq = 500.0\n')
    spec = load_campaign(path)
    out = tmp_path / "out"
    first = run_campaign(spec, out, workers=1)
    assert first["computed"] == 3
    samples = out / "samples"
    assert len(read_checkpoints(spec, samples)) == 3
    f = samples / "000001.json"
    good = f.read_text()
    assert unseal(good)["row"]
    f.write_text(good[: len(good) // 2])                     # truncated
    g = samples / "000002.json"
    doc = json.loads(g.read_text())
    doc["row"]["tampered"] = True
    g.write_text(json.dumps(doc))                            # altered, checksum kept
    assert sorted(read_checkpoints(spec, samples)) == [0]
    again = run_campaign(spec, out, workers=1)
    assert again["computed"] == 2 and again["reused"] == 1
    assert f.read_text() == good
    assert not [p for p in os.listdir(samples) if p.endswith(".tmp")]
