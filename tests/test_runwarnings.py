"""run.json warnings: what slamnav logs at WARNING in the running thread, one line each."""

import logging
import threading

from slamnav.runwarnings import MAX_WARNINGS, collect_warnings, merge_warnings


def test_collects_slamnav_warnings_of_this_thread_only():
    lg = logging.getLogger("slamnav.io.somewhere")
    with collect_warnings() as got:
        lg.warning("gap of %.1f s\nsecond line", 2.0)
        lg.info("not a warning")
        logging.getLogger("other.package").warning("not slamnav")
        t = threading.Thread(target=lambda: lg.warning("another run's thread"))
        t.start()
        t.join()
        lg.error("an error that did not stop the run")
    lg.warning("after the block")
    assert got == ["gap of 2.0 s", "an error that did not stop the run"]


def test_collects_even_when_logging_is_silenced():
    root = logging.getLogger()
    old = root.level
    root.setLevel(logging.CRITICAL)
    try:
        with collect_warnings() as got:
            logging.getLogger("slamnav.x").warning("kept")
    finally:
        root.setLevel(old)
    assert got == ["kept"] and logging.getLogger("slamnav").level == logging.NOTSET


def test_merge_keeps_order_drops_repeats_and_caps():
    assert merge_warnings(["a", "b"], ["b", "c\nd"], ()) == ["a", "b", "c"]
    many = merge_warnings([f"w{i}" for i in range(MAX_WARNINGS + 50)])
    assert len(many) == MAX_WARNINGS and many[-1] == "... and 51 more warnings (see the log)"
