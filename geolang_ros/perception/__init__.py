"""Helpers of the perception node: query queue, frame buffers, decoding, result building.

Everything here is plain Python plus message classes, so it can be tested without a running graph;
``geolang_ros.nodes.perception_node`` only wires these to topics, parameters and a service.
"""
