"""Figures are rendered once: TensorBoard's image of a figure is the PNG file saved beside it."""

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from ur10fd.io import plots
from ur10fd.io.tensorboard import TensorBoardRun


def test_tensorboard_image_is_the_saved_png(tmp_path):
    history = [{"epoch": i, "train_loss": 1.0 / i, "val_loss": 1.2 / i, "val_accuracy": 0.5, "lr": 0.01}
               for i in range(1, 30)]
    fig = plots.curves_figure(history)
    tb = TensorBoardRun(tmp_path / "tb")
    tb.figure("figures/curves", fig, 29)
    plots.save(fig, tmp_path / "curves.png")
    tb.close()
    png = (tmp_path / "curves.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    ea = EventAccumulator(str(tmp_path / "tb"), size_guidance={"images": 0})
    ea.Reload()
    (img,) = ea.Images("figures/curves")
    assert img.step == 29 and img.encoded_image_string == png
    w, h = plots.png_bytes(fig)[1]
    assert (img.width, img.height) == (w, h) and w > 100 and h > 100


def test_the_curves_mark_the_kept_epoch():
    """curves.png marks the epoch whose weights the run kept, on both panels, in the legend."""
    history = [{"epoch": i, "train_loss": 1.0 / i, "val_loss": 1.2 / i, "val_accuracy": 0.5, "lr": 0.01}
               for i in range(1, 30)]
    fig = plots.curves_figure(history, 17, "best epoch restored")
    for ax in fig.axes[:2]:
        marks = [ln for ln in ax.get_lines() if list(ln.get_xdata()) == [17, 17]]
        assert len(marks) == 1, ax.get_ylabel()
        assert "best epoch restored (17)" in [t.get_text() for t in ax.get_legend().get_texts()]
    plain = plots.curves_figure(history)
    assert not [ln for ax in plain.axes for ln in ax.get_lines() if list(ln.get_xdata()) == [17, 17]]
