"""Suite-wide collection order.

pytest-xdist (``--dist loadfile``) hands whole files to workers in collection order,
so the longest files go first: started last, one of them would run on alone at the
end while the other workers sit idle (longest-processing-time-first scheduling).
The list is only an ordering hint from measured durations; files not in it keep
their usual order, and every test still runs.
"""

LONGEST_FIRST = (
    "tests/system/gcs/test_relay_impairments.py",
    "tests/system/gcs/test_crash_safety.py",
    "tests/gcs/verify/test_paper.py",
    "tests/system/gcs/test_relay_cut.py",
    "tests/system/gcs/test_cli_errors.py",
    "tests/gcs/app/test_forms.py",
    "tests/system/test_tune_upload.py",
    "tests/system/test_excite_system.py",
    "tests/system/gcs/test_lossy_relay.py",
    "tests/system/test_formation.py",
    "tests/system/gcs/test_cli_fly.py",
    "tests/gcs/ident/test_emulator_logs.py",
    "tests/system/gcs/test_signing_system.py",
    "tests/system/gcs/test_swarm_gcs.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {path: i for i, path in enumerate(LONGEST_FIRST)}
    # a stable sort: tests inside a file, and files outside the list, keep their order
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(rank)))
