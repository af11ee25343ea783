"""The teacher station (``diseil teach``): a web page on 127.0.0.1 through which a person
answers the relay's requests and drives the demonstrations (see nodes/station.py)."""
