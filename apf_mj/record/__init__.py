"""Recording: Foxglove topics, the MCAP writer and reader, and the live WebSocket view.

:mod:`~apf_mj.record.topics` builds the messages of each update; :mod:`~apf_mj.record.writer`
writes them to MCAP; :mod:`~apf_mj.record.live` serves them live; :mod:`~apf_mj.record.reader`
reads recordings back (``info``, ``recover``).
"""

from apf_mj.record.reader import read_info, recover

__all__ = [
    "read_info",
    "recover",
]
