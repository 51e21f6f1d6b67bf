"""Assemble a recipe (junctions + roads) into a :class:`TownMap`."""

from __future__ import annotations

import numpy as np

from harness.world.layout import MapLayers
from harness.world.map import SidewalkGraph, TownMap
from harness.world.towns.builder import NetworkBuilder
from harness.world.towns.dressing import (
    build_areas,
    build_buildings,
    build_markings,
    build_parking,
    build_spawns,
)
from harness.world.towns.furniture import place_furniture
from harness.world.towns.specs import JunctionSpec, RoadSpec
from harness.world.towns.walkways import build_sidewalk_graph


def assemble(name: str, junctions: list[JunctionSpec], roads: list[RoadSpec], *,
             parking_fraction: float = 0.35, building_density: float = 0.9,
             extra_unavailable: tuple = ()) -> TownMap:
    """Build the network, furniture and layers of a recipe.

    Args:
        name: town name (also seeds the deterministic parking/building choices).
        junctions, roads: the recipe.
        parking_fraction: share of possible curb spots holding a parked car.
        building_density: share of candidate building lots kept.
        extra_unavailable: additional non-drivable ``Area`` s (islands, medians).
    """
    nb = NetworkBuilder(junctions, roads).build()
    furn = place_furniture(nb)
    road, side, verge = build_areas(nb, furn)
    verge = verge + tuple(extra_unavailable)
    keep_out = [a.polygon for a in road + side + verge]
    buildings = build_buildings(nb, name, keep_out, building_density)
    stop_lines = tuple(sl for rec in furn.traffic_lights + furn.stop_signs
                       for sl in rec.stop_lines)
    allp = np.concatenate([a.polygon for a in road + side + verge + buildings])
    lo, hi = allp.min(axis=0) - 10.0, allp.max(axis=0) + 10.0
    layers = MapLayers(road, side, verge, buildings, build_markings(nb), furn.crosswalks,
                       stop_lines, (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
    nodes, edges, ecw = build_sidewalk_graph(nb, furn)
    lane_junction = {idx: furn.junction_ids[j] for idx, j in nb.lane_junction.items()}
    return TownMap(
        name, nb.net, layers=layers, junctions=furn.junctions,
        traffic_lights=furn.traffic_lights, stop_signs=furn.stop_signs,
        crosswalks=furn.crosswalks, successors=nb.successors, speed_limits=nb.speed,
        lane_junction=lane_junction, control=furn.control,
        spawn_points=build_spawns(nb), parking_spots=build_parking(nb, name, parking_fraction),
        sidewalk_graph=SidewalkGraph(nodes, edges, ecw),
    )
