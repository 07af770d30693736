NAME : tiny
TYPE : TPP
COMMENT : hand-made: depot and three markets, two products
DIMENSION : 4
EDGE_WEIGHT_TYPE : EUC_2D
DISPLAY_DATA_TYPE : COORD_DISPLAY
NODE_COORD_SECTION :
1 0 0
2 3 4
3 6 0
4 0 7
DEMAND_SECTION :
2
1 1
2 1
OFFER_SECTION :
1 0
2 1  1 10 1
3 2  1 2 1  2 3 1
4 1  2 1 1
EOF
