"""cli/args.py: the argument parsers the commands and scripts share."""

from jaxtransport.cli.args import int_list


def test_group_lists():
    assert int_list("3,4,5,6") == (3, 4, 5, 6)
    assert int_list("3-6,8") == (3, 4, 5, 6, 8)
