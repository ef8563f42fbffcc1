"""The `rig` command line."""
import click


@click.group()
def main():
    """spinrig: drive the spin-controlled ball launch rig."""


if __name__ == "__main__":
    main()
