"""Ingestion of raw traversals: listing, decoding, validation and quarantine of frames.

Plain modules (no Kedro): ``sources`` lists frames from the raw layout or from Cambridge
Landmarks, ``decode`` decodes one frame and measures it, ``stream`` runs decoding on worker
processes with bounded memory, ``validate`` applies the per-traversal checks and
``condition`` classifies a traversal as day or night from its luminance.
"""
