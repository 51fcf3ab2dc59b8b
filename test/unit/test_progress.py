"""Progress of multi-run experiments: shown on request (or a terminal), silent otherwise."""

from hadamard_contact_ros.experiment.progress import Progress


def test_progress_counts_runs_and_estimates_the_rest(capsys):
    p = Progress(3, 'bilateral', enabled=True)
    p.start('modal')
    p.finish_one()
    p.start('position_symmetric')
    out = capsys.readouterr().out.splitlines()
    assert out[0] == 'bilateral: [1/3] modal'
    assert out[1].startswith('bilateral: [2/3] position_symmetric (about ') and out[1].endswith(' s left)')


def test_progress_is_silent_when_not_asked_or_for_one_run(capsys):
    for p in (Progress(3, 'x', enabled=False), Progress(1, 'x', enabled=True)):
        p.start('a')
    assert capsys.readouterr().out == ''
