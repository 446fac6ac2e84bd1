offroad_area(scenario DEPENDS core terrain)
