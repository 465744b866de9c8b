<!-- expect line 4 "SubTree 'LegStep' has no port 'lge' (its keys: leg) (did you mean 'leg'?)": a misspelt SubTree port -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <SubTree ID="LegStep" lge="{swing_leg}"/>
  </BehaviorTree>
  <BehaviorTree ID="LegStep">
    <NonProbeStep leg="{leg}"/>
  </BehaviorTree>
</root>
