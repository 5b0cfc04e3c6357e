"""gest-drake: robot learning by imitation from monocular video, built as a Drake systems diagram."""

__version__ = "0.1.0"
