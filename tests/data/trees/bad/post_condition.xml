<!-- expect line 5 "_onSuccess: column 8: unexpected end of script": a post-condition script that does not parse -->
<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <Sequence>
      <NonProbeStep leg="{leg}" _onSuccess="stepped:="/>
      <GoalReached _while="(true"/>
    </Sequence>
  </BehaviorTree>
</root>
