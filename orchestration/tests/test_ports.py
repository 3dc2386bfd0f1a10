import pytest

from orchestration import ports


def test_urls_are_udpm_ttl0_on_the_project_group_only():
    assert ports.lcm_url(7850) == "udpm://239.255.76.67:7850?ttl=0"
    with pytest.raises(ValueError, match="1024..65535"):
        ports.lcm_url(80)


def test_ranges_do_not_overlap_and_are_checked():
    assert ports.EXPERIMENTS.port(0) == 7800 and ports.EXPERIMENTS.port(49) == 7849
    assert ports.TESTS.port(0) == 7850 and ports.TESTS.port(49) == 7899
    assert ports.SWEEPS.port(0) == 7900
    with pytest.raises(ValueError, match="outside the port range 7800..7849"):
        ports.EXPERIMENTS.port(50)
    with pytest.raises(ValueError):
        ports.TESTS.port(-1)


def test_prefixes_are_clean():
    assert ports.run_prefix("straight push/1") == "straight_push_1/"
    assert ports.run_prefix("") == "run/"
