"""``screwgrasp train`` and ``screwgrasp model``: fit, inspect and evaluate the metric network."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from screwgrasp.cli.output import print_json, reported_errors

model_app = typer.Typer(help="Shipped metric networks: cards and evaluation.", no_args_is_help=True)


def train(
    data: Annotated[list[Path], typer.Option("--data", help="Dataset directory from datagen (repeatable).")],
    out: Annotated[Path, typer.Option("--out", help="Output directory, e.g. models/weights/NAME.")],
    optimizer: Annotated[str, typer.Option("--optimizer", help="sgd (the paper's) or adam.")] = "sgd",
    lr: Annotated[float, typer.Option("--lr", help="Learning rate.")] = 1e-3,
    epochs: Annotated[int, typer.Option("--epochs", min=1, help="Epochs.")] = 150,
    batch_size: Annotated[int, typer.Option("--batch-size", min=2, help="Pairs per step.")] = 150,
    width: Annotated[int, typer.Option("--width", min=4, help="Units per hidden layer.")] = 64,
    seed: Annotated[int, typer.Option("--seed", help="Seed of split, initialisation and shuffling.")] = 0,
    threads: Annotated[int | None, typer.Option("--threads", min=1, help="torch intra-op threads.")] = None,
    init: Annotated[
        str | None,
        typer.Option(
            "--init",
            help="Start from shipped model NAME's weights (models/weights/NAME, checksum verified; same width) "
            "instead of a fresh initialisation; the card records its name and sha256.",
        ),
    ] = None,
    weight_decay: Annotated[
        float,
        typer.Option(
            "--weight-decay",
            min=0.0,
            help="Weight decay on every parameter: decoupled (AdamW) with adam, an L2 gradient term with sgd; "
            "0 for none.",
        ),
    ] = 0.0,
    keep: Annotated[
        str,
        typer.Option(
            "--keep",
            help="Weights to write: last (the last epoch's) or best (the epoch with the lowest held-out loss).",
        ),
    ] = "last",
    as_json: Annotated[bool, typer.Option("--json", help="Print the model card as JSON.")] = False,
) -> None:
    """Train the metric network (held-out split by cuboid); writes weights, card and loss curve.

    --init NAME fine-tunes shipped model NAME (loaded through models.registry, so its checksum is
    verified; --width must be its width) and keeps its input standardisation. --weight-decay sets
    the decay (torch.optim.AdamW's decoupled decay with adam, SGD's L2 term with sgd; default 0,
    the plain optimiser). --keep best writes the weights of the epoch with the lowest held-out loss
    (the card's "kept" says which); --keep last (default) those of the last epoch.
    """
    import torch

    from models.network import NetworkConfig
    from models.train import TrainConfig
    from models.train import train as run_train

    if optimizer not in ("sgd", "adam"):
        raise typer.BadParameter("use sgd or adam", param_hint="--optimizer")
    if keep not in ("best", "last"):
        raise typer.BadParameter("use best or last", param_hint="--keep")
    config = TrainConfig(
        optimizer=optimizer,  # type: ignore[arg-type]
        lr=lr,
        epochs=epochs,
        batch_size=batch_size,
        seed=seed,
        network=NetworkConfig(width=width),
        weight_decay=weight_decay,
        keep=keep,  # type: ignore[arg-type]
    )
    if threads:
        torch.set_num_threads(threads)
    with reported_errors(as_json):
        result = run_train(data, out, config, init=init)
    card = {k: v for k, v in result.card.items() if k != "curve"}
    if as_json:
        print_json(card)
        return
    typer.echo(
        f"{card['name']}: held-out Spearman {card['held_out_spearman_median']:.4f}, top-10 fraction "
        f"{card['held_out_top10_fraction_median']:.4f}, loss {card['train_loss']:.5f} / {card['held_out_loss']:.5f} "
        f"(epoch {card['kept']['epoch']}, {card['kept']['rule']}) -> {result.out}"
    )


@model_app.command("info")
def model_info(
    name: Annotated[str | None, typer.Argument(help="Model name (all shipped models when omitted).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the cards as JSON.")] = False,
) -> None:
    """Print the model cards of the shipped weights (checksums verified)."""
    from models.registry import DEFAULT_MODEL, available_models, load_model

    with reported_errors(as_json):
        names = [name] if name else available_models()
        cards = {n: {k: v for k, v in load_model(n).card.items() if k != "curve"} for n in names}
    if as_json:
        print_json({"default": DEFAULT_MODEL, "models": cards})
        return
    for n, card in cards.items():
        default = " (default)" if n == DEFAULT_MODEL else ""
        typer.echo(
            f"{n}{default}: families {card['families']}, {card['points']['train']} train points, "
            f"held-out Spearman {card['held_out_spearman_median']:.4f}, "
            f"top-10 {card['held_out_top10_fraction_median']:.4f}, sha256 {card['sha256'][:12]}... (verified)"
        )


@model_app.command("eval")
def model_eval(
    family: Annotated[str, typer.Option("--family", help="v1 or v2: the family of the fresh cuboids.")],
    cuboids: Annotated[int, typer.Option("--cuboids", min=1, help="Fresh cuboids to label.")] = 20,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the fresh cuboids (training used 0).")] = 1000,
    draws: Annotated[int | None, typer.Option("--draws", min=1, help="Friction draws (family default).")] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="LocalCluster worker processes.")] = None,
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="Dask scheduler address.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Score every shipped model on fresh held-out cuboids labelled by the SOCP."""
    from models.evaluate import evaluate_models

    with reported_errors(as_json):
        result = evaluate_models(
            family, cuboids=cuboids, seed=seed, draws=draws, workers=workers, scheduler=scheduler, progress=not as_json
        )
    if as_json:
        print_json(result)
        return
    typer.echo(f"{result['cuboids']} fresh {family} cuboids (seed {seed}), {result['groups']} groups:")
    for n, m in result["models"].items():
        typer.echo(
            f"  {n}: Spearman median {m['spearman_median']:.4f}, "
            f"top-10 fraction median {m['top10_fraction_median']:.4f}"
        )
