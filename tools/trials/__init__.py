"""``usv trials``: the standard manoeuvring trials of a hull (turning circle, zig-zag,
pull-out, reverse spiral, stopping) run in process on the plant core, judged by the IMO
criteria (MSC.137(76)). Reference: docs/trials.md."""
