# core: no core/ header, but the public API it uses (include/offroad/) is implemented there
offroad_area(control DEPENDS core)
