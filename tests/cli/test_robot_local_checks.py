"""`sh-opt robot` checks every purely local argument before any network access (`--hunt -1`
used to be sent to the server first): exit 2, one line naming the argument, nothing sent."""

from __future__ import annotations

import pytest

from sh_opt.cli import main

OK = ["--server", "http://127.0.0.1:9", "--token", "x", "--hunt", "1"]


def _no_network(*args, **kwargs):
    raise AssertionError("the robot went to the network before checking its arguments")


@pytest.mark.parametrize(("change", "message"), [
    ({"--hunt": "-1"}, "--hunt must be a hunt id (1 or more), got -1"),
    ({"--hunt": "0"}, "--hunt must be a hunt id (1 or more), got 0"),
    ({"--retries": "-1"}, "--retries must be >= 0, got -1"),
    ({"--wait-verdicts": "-5"}, "--wait-verdicts must be >= 0 seconds, got -5.0"),
    ({"--wait-verdicts": "nan"}, "--wait-verdicts must be >= 0 seconds, got nan"),
    ({"--policy": "no-such-policy"}, "unknown policy 'no-such-policy'"),
    ({"--world": "no/such/world.json"}, "no/such/world.json"),
    ({"--server": "http://"}, "server URL has no host: 'http://'"),
    ({"--server": "http://127.0.0.1:port"}, "server URL 'http://127.0.0.1:port': Port"),
    ({"--server": "ftp://x"}, "http:// or https://"),
])
def test_local_arguments_are_checked_before_any_request(monkeypatch, capsys, change, message):
    monkeypatch.setattr("sh_opt.client.Client.request", _no_network)
    monkeypatch.setattr("sh_opt.client.Client._connection", _no_network)
    argv = list(OK)
    for option, value in change.items():
        if option in argv:
            argv[argv.index(option) + 1] = value
        else:
            argv += [option, value]
    assert main(["robot", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert captured.err.startswith("sh-opt: error: ") and message in captured.err, captured.err
