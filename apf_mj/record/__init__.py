"""Recording: Foxglove topics, the MCAP writer and reader, and the live WebSocket view.

:mod:`~apf_mj.record.topic_table` lists the topics; :mod:`~apf_mj.record.publisher` builds
the messages of each update from its row (:mod:`~apf_mj.record.row`);
:mod:`~apf_mj.record.writer` writes them to MCAP; :mod:`~apf_mj.record.live` serves them live;
:mod:`~apf_mj.record.reader` reads recordings back (``info``, ``recover``).
"""

from apf_mj.record.reader import read_info, recover

__all__ = [
    "read_info",
    "recover",
]
