"""REP-155 body ids: one per appearance, never reused, also when a restarted detector repeats its own ids."""

from __future__ import annotations

import random

from movement_common.hri_ids import ID_LENGTH, BodyIds


def test_each_appearance_gets_its_own_id_and_none_is_reused():
    ids = BodyIds(timeout_s=1.0, rng=random.Random(0))
    a = ids.seen('kitchen', '1_1', 0.0)
    b = ids.seen('hall', '1_1', 0.0)                 # the same detector id on another camera: another body
    assert a.hri_id != b.hri_id and len(a.hri_id) == ID_LENGTH and a.hri_id.isalpha()
    assert ids.seen('kitchen', '1_1', 0.5).hri_id == a.hri_id
    assert [t.hri_id for t in ids.expire(2.0)] == [a.hri_id, b.hri_id] and ids.ids == []
    c = ids.seen('kitchen', '1_2', 2.1)              # the body came back: a new appearance, a new id
    assert c.hri_id not in (a.hri_id, b.hri_id)


def test_a_restarted_detector_s_bodies_get_new_ids_after_its_silence():
    ids = BodyIds(timeout_s=1.0, rng=random.Random(1))
    first = {b: ids.seen('kitchen', b, 0.0).hri_id for b in ('1_1', '2_2')}
    assert ids.expire(2.5) and ids.ids == []             # respawn delay + start: longer than the timeout
    again = {b: ids.seen('kitchen', b, 2.6).hri_id for b in ('2_2', '1_1')}   # the same detector ids, any order
    assert not set(again.values()) & set(first.values())


def test_ids_stay_unique_over_many_appearances():
    ids = BodyIds(timeout_s=0.0, rng=random.Random(2))
    got = [ids.seen('cam', f'1_{n}', float(n)).hri_id for n in range(1, 3001)]
    assert len(set(got)) == len(got)
